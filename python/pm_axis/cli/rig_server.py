"""``pm-axis rig-server``: the scenario's simulated rig (truth plant, sensors, faults) served over UDP
(docs/udp.md), in real time on its own clock or in lockstep, until Ctrl-C; ``pm-axis run --io udp://H:P``
and `pm_axis.UdpIO` are its clients."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any

from .common import SCENARIO_HELP, add_command, bounded_int, dump, load_scenario, progress

__all__ = ["add_parser", "cmd_rig_server"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``rig-server``."""
    rs = add_command(
        subparsers,
        "rig-server",
        help="serve the scenario's simulated rig over UDP (hardware in the loop, another process)",
        description="Serves the scenario's simulated rig (truth plant, sensors, faults) over UDP with the "
        "datagram layout of docs/udp.md. In real time the rig runs on the server's clock from the first hello; "
        "with --lockstep it advances one sample per command, so that `pm-axis run SCENARIO --io udp://H:P` "
        "reproduces the in-process run exactly. Runs until Ctrl-C, then prints what it saw.",
    )
    rs.add_argument("scenario", help=SCENARIO_HELP)
    rs.add_argument("--host", default="127.0.0.1", help="the address to listen on (default: 127.0.0.1)")
    rs.add_argument(
        "--port",
        type=bounded_int(0, 65535),
        default=5005,
        metavar="P",
        help="UDP port, 0 for a free one (default: 5005)",
    )
    rs.add_argument("--lockstep", action="store_true", help="one sample per command (default: real time)")
    rs.add_argument("--json", action="store_true", help="machine-readable output at the end")
    rs.set_defaults(func=cmd_rig_server)


def cmd_rig_server(args: argparse.Namespace) -> int:
    """Serves until Ctrl-C or SIGTERM (exit code 0), then prints the server's counts."""
    from ..runner import RigServer
    from ..simulation import CancelToken

    sc = load_scenario(args.scenario)
    server = RigServer(sc, args.host, args.port, args.lockstep)
    mode = "lockstep" if args.lockstep else "real time"
    # The one line a script waits for (with --port 0 it names the port).
    print(f"serving {sc.name} on udp://{args.host}:{server.port} ({mode})", flush=True)
    token = CancelToken()
    box: dict[str, Any] = {}
    # Ctrl-C and SIGTERM stop the server cleanly (also where a shell started it in the background with
    # SIGINT ignored).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: token.cancel())

    def job() -> None:
        try:
            box["counts"] = server.serve(token)
        except BaseException as e:  # raised again in this thread
            box["error"] = e

    worker = threading.Thread(target=job, name="pm-axis rig-server", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.2)
    if "error" in box:
        raise box["error"]
    counts = box.get("counts", {})
    if args.json:
        dump({"scenario": sc.name, "port": server.port, "lockstep": args.lockstep, "counts": counts})
    else:
        progress("rig server stopped: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    sys.stdout.flush()
    return 0
