"""Bokeh figure builders, shared by the dashboard and the headless export: one
run (`run`), sweeps (`sweeps`) and the paper's figures (`paper`). Plain Bokeh: no
Panel, and no import of the web app or the command line."""
