# The teaching container: the transzone dashboard for a class, plus `transzone export`
# (Bokeh + Selenium + Debian's Chromium). Build, run and settings: docs/container.md.
#   docker build -t transzone .
#   docker run -p 5006:5006 -v transzone-cache:/data/cache \
#     -e TRANSZONE_ALLOW_WEBSOCKET_ORIGIN=localhost:5006 transzone
# Checked without a Docker engine (debootstrap + buildah): scripts/container-check.sh.
FROM docker.io/library/debian:bookworm-slim

ENV DEBIAN_FRONTEND=noninteractive \
    LANG=C.UTF-8

# libgomp1 gives numba its OpenMP threading layer: without it numba falls back to the
# workqueue layer, which aborts the server when two sessions solve at once.
# Chromium and its driver for the PNG export; fonts-liberation is only a recommendation
# of chromium, but without it the figures' text may be missing. Nothing else that
# chromium recommends is needed headless. No manuals, docs or translations (~100 MB).
RUN printf 'path-exclude %s\n' '/usr/share/doc/*' '/usr/share/man/*' '/usr/share/info/*' \
        '/usr/share/locale/*' >/etc/dpkg/dpkg.cfg.d/transzone-excludes \
    && printf 'path-include %s\n' '/usr/share/doc/*/copyright' \
        '/usr/share/locale/locale.alias' >>/etc/dpkg/dpkg.cfg.d/transzone-excludes \
    && apt-get update \
    && apt-get install -y --no-install-recommends \
        python3 python3-venv libgomp1 tini chromium chromium-driver fonts-liberation \
    && apt-get clean \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /var/log/apt /var/log/dpkg.log

RUN useradd --create-home --uid 1000 --user-group --shell /usr/sbin/nologin transzone \
    && python3 -m venv /opt/venv \
    && mkdir -p /data/cache /opt/numba-cache \
    && chown transzone:transzone /data/cache \
    && chmod 1777 /opt/numba-cache

ENV PATH=/opt/venv/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# A CA bundle for pip, only where PyPI is reached through a TLS-inspecting proxy:
#   buildah bud -v /etc/ssl/certs/ca-certificates.crt:/run/build-ca.crt:ro \
#     --build-arg PIP_CA_BUNDLE=/run/build-ca.crt ...
# (a bind mount of the build, given to pip and its build environments as PIP_CERT:
# nothing of it stays in the image).
ARG PIP_CA_BUNDLE=

# The dependencies first, from pyproject.toml alone (README.md, which it names, as an
# empty stand-in), so that a change of the code or the README rebuilds only the small
# layers below.
COPY pyproject.toml /src/
RUN if [ -n "$PIP_CA_BUNDLE" ]; then export PIP_CERT="$PIP_CA_BUNDLE"; fi \
    && touch /src/README.md \
    && pip install /src \
    && pip uninstall -y transzone \
    && rm -rf /src/build /src/*.egg-info

COPY . /src
RUN if [ -n "$PIP_CA_BUNDLE" ]; then export PIP_CERT="$PIP_CA_BUNDLE"; fi \
    && pip install --no-deps /src \
    && rm -rf /src

ENV TRANSZONE_CACHE_DIR=/data/cache \
    TRANSZONE_CACHE_SIZE_MB=2048 \
    TRANSZONE_CACHE_RESULTS_MB=512 \
    NUMBA_CACHE_DIR=/opt/numba-cache \
    NUMBA_THREADING_LAYER=threadsafe \
    TRANSZONE_PORT=5006 \
    TRANSZONE_ALLOW_WEBSOCKET_ORIGIN= \
    TRANSZONE_NUM_PROCS=1 \
    TRANSZONE_NUM_THREADS=4 \
    BOKEH_IN_DOCKER=1

USER transzone
WORKDIR /home/transzone

# Compile the numba kernels once at build time (one uncached solve) so that the
# first student does not wait ~20 s for the compiler. Numba keys its cache by CPU: on
# another processor the kernels are compiled again, into the same folder, which any
# user may write (numba refuses to run a cached kernel from a folder it cannot write:
# `docker run --user` with another uid).
# The dashboard's resolution; exit code 3 (a non-ok status) would do as well.
RUN rc=0; transzone solve --no-cache --dx 0.1 --f-max 2000 --out /tmp/prewarm.csv \
        || rc=$?; rm -f /tmp/prewarm.csv; [ "$rc" -eq 0 ] || [ "$rc" -eq 3 ] \
    && find /opt/numba-cache -mindepth 1 -exec chmod a+rwX {} +

VOLUME /data/cache
EXPOSE 5006

HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python3", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/liveness' % os.environ.get('TRANSZONE_PORT', '5006'), timeout=4)"]

# tini reaps Chromium's children and, with -g, passes a stop signal to the whole process
# group (the forked server processes of TRANSZONE_NUM_PROCS > 1 included).
ENTRYPOINT ["tini", "-g", "--"]
CMD ["transzone", "serve", "--address", "0.0.0.0"]
