"""The dashboard, a Panel app: the page (`dashboard`), the Sweeps tab
(`sweep_view`), the widget model (`state`), streaming into Bokeh sources
(`streaming`), worker threads handing results to a session (`session_thread`) and
the server (`server`). `panel serve app/web/dashboard.py` serves it too."""
