"""Start the dashboard server: `serve(...)`, `python -m app.web.server` or
`transzone serve`.

Panel is imported only when the server starts, so building the command line's
parser with `add_arguments` stays fast and GUI-free.
"""

from __future__ import annotations

import argparse
import logging
import socket
import sys
import time
import urllib.request

DEFAULT_ADDRESS = "127.0.0.1"
DEFAULT_PORT = 5006


def free_port(address: str = DEFAULT_ADDRESS) -> int:
    """A port that is free on `address` now (for a server started next)."""
    with socket.socket() as s:
        s.bind((address, 0))
        return s.getsockname()[1]


def wait_live(url: str, proc, timeout: float = 60.0) -> None:
    """Poll url/liveness until it answers; RuntimeError if the server process
    `proc` (a subprocess.Popen) exits first or nothing answers within timeout [s]."""
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise RuntimeError("the server exited")
        try:
            with urllib.request.urlopen(f"{url}/liveness", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:  # URLError, ConnectionError, TimeoutError
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"no /liveness after {timeout:g} s")
        time.sleep(0.2)


def websocket_origins(address: str, port: int, allowed=None) -> list[str]:
    """The allowed websocket origins: the given ones, else this host's own names."""
    if allowed:
        return list(allowed)
    hosts = ["localhost", "127.0.0.1"]
    if address not in hosts and address not in ("0.0.0.0", "::", ""):
        hosts.append(address)
    return [f"{host}:{port}" for host in hosts]


def serve(
    address: str = DEFAULT_ADDRESS,
    port: int = DEFAULT_PORT,
    allow_websocket_origin=None,
    num_threads: int | None = None,
    show: bool = False,
    num_procs: int = 1,
    threaded: bool = False,
):
    """Serve the dashboard at http://address:port/ with a /liveness endpoint.

    allow_websocket_origin: list of 'host:port' (default: localhost, 127.0.0.1 and
    the address itself); num_threads: Panel's thread pool for callbacks (None: the
    event loop runs them; solves always run in the dashboard's own worker pool);
    num_procs: forked server processes (1 in tests: killing the parent does not
    stop the children). Blocks until stopped unless threaded (then returns the
    server thread, whose `stop()` ends it).
    """
    import panel as pn

    from app.web.dashboard import TITLE, create_app

    if num_threads is not None:
        pn.config.nthreads = int(num_threads)
    return pn.serve(
        {"/": create_app},
        port=int(port),
        address=address,
        websocket_origin=websocket_origins(address, port, allow_websocket_origin),
        show=show,
        title=TITLE,
        liveness=True,
        num_procs=int(num_procs),
        threaded=threaded,
        start=True,
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `transzone serve` (and of `python -m app.web.server`)."""
    parser.add_argument(
        "--address",
        default=DEFAULT_ADDRESS,
        help="address to listen on (0.0.0.0 in a container)",
    )
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="TCP port")
    parser.add_argument(
        "--allow-websocket-origin",
        action="append",
        default=None,
        metavar="HOST[:PORT]",
        help="allowed websocket origin, repeatable (default: localhost, 127.0.0.1 "
        "and the address, at the port)",
    )
    parser.add_argument(
        "--num-threads",
        type=int,
        default=None,
        metavar="N",
        help="threads for Panel's callbacks (default: the event loop)",
    )
    parser.add_argument(
        "--num-procs",
        type=int,
        default=1,
        metavar="N",
        help="server processes (forked; stop the whole process group)",
    )
    parser.add_argument(
        "--show", action="store_true", help="open the dashboard in a browser"
    )
    parser.add_argument(
        "--log-level",
        choices=("debug", "info", "warning", "error"),
        default="info",
        help="level of the dashboard's log (requests, results) on stderr",
    )


def run(args: argparse.Namespace) -> int:
    """Serve with the parsed options until interrupted; 0 on a clean stop."""
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(message)s"))
    app_log = logging.getLogger("app")
    app_log.addHandler(handler)
    app_log.setLevel(getattr(logging, args.log_level.upper()))
    try:
        serve(
            address=args.address,
            port=args.port,
            allow_websocket_origin=args.allow_websocket_origin,
            num_threads=args.num_threads,
            show=args.show,
            num_procs=args.num_procs,
        )
    except KeyboardInterrupt:
        pass
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m app.web.server", description="Serve the transzone dashboard."
    )
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
