"""``mu-can run``: the daemon, until SIGTERM or SIGINT (INTERFACE section 1)."""

from __future__ import annotations

import argparse
import errno
import logging
import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mu_can.config.paths import SYSTEM_CONFIG_PATH
from mu_can.daemon.logs import configure_logging
from mu_can.daemon.signals import StopDuringStartUp, handle_signals
from mu_can.errors import ConfigError, Problem

if TYPE_CHECKING:
    from collections.abc import Callable

    from mu_can.config import Config

_log = logging.getLogger("mu_can.run")


def add_subparser(subparsers: Any) -> None:
    """Register ``run``."""
    parser = subparsers.add_parser(
        "run",
        help="the daemon: estimate mu from the live bus and broadcast it",
        description=(
            "Open the configured CAN bus, decode the inputs, run the estimator at rate_hz and "
            "broadcast the estimate, until SIGTERM or SIGINT. SIGHUP rereads the "
            "configuration (an invalid one, or a bus that cannot open, is logged and the "
            "running one kept). Under systemd (Type=notify) it reports READY=1, WATCHDOG=1, "
            "STATUS= and STOPPING=1."
        ),
    )
    parser.add_argument(
        "--config", type=Path, metavar="FILE",
        help=f"the YAML configuration (default: {SYSTEM_CONFIG_PATH}; without it, run refuses "
             "to start rather than broadcast the packaged reference vehicle's estimates)",
    )
    # system_config: where the configuration is without --config; None: SYSTEM_CONFIG_PATH
    # (a seam for tests, not an option).
    parser.set_defaults(func=run, system_config=None)


def run(args: argparse.Namespace) -> int:
    """Run the daemon until a stop signal; 0 after a clean stop, also one during start-up.

    The signal handlers come first: a SIGTERM while the configuration loads and the kernels
    warm up (or compile, which may take minutes) ends the start-up at once, and a SIGHUP
    then is kept for the loop's first step rather than killing the process (SIGHUP's
    default action).
    """
    configure_logging(logging.DEBUG if args.debug else logging.INFO, os.environ)
    stop, running, reload_requested = threading.Event(), threading.Event(), threading.Event()
    try:
        with handle_signals(stop, reload_requested.set, starting=lambda: not running.is_set()):
            system_path = (SYSTEM_CONFIG_PATH if args.system_config is None
                           else args.system_config)
            path = config_path(args.config, system_path)
            _log.info("starting with %s", path)
            return _run_daemon(path, stop, running, reload_requested)
    except StopDuringStartUp:
        _log.info("stopped during start-up")
        return 0


def config_path(given: Path | None, system_path: Path) -> Path:
    """The configuration to run: ``given``, else ``system_path`` if it exists.

    Raises
    ------
    ConfigError
        Neither is there: the packaged default describes the project's reference vehicle,
        whose estimates must not go out on a real car's bus.
    """
    if given is not None:
        return given
    if system_path.exists():
        return system_path
    raise ConfigError([Problem(os.fspath(system_path), "",
                               "not found; write the car's configuration there or pass one "
                               "with --config FILE (mu-can check-config validates it)")])


def _run_daemon(path: Path, stop: threading.Event, running: threading.Event,
                reload_requested: threading.Event) -> int:
    """Load ``path``, build its daemon and run it until ``stop``; the exit code.

    Imported only here, under the signal handlers: the configuration and the kernels pull in
    numba, and a first start after an install compiles (said, and the start timeout extended).
    """
    import can

    from mu_can.config import load_config
    from mu_can.daemon.loop import Daemon
    from mu_can.daemon.notify import SdNotifier
    from mu_can.daemon.realtime import setup_realtime
    from mu_can.kernel_cache import compile_kernels, compile_notice

    notifier = SdNotifier.from_environ()
    try:
        with compile_notice(notifier.notify) as compiling:
            config = load_config(path)
            if compiling:
                _compile_beside_the_signals(lambda: compile_kernels([config], simulator=False))
        daemon = Daemon(config, stop, notifier=notifier, running=running,
                        reload_requested=reload_requested)
        setup_realtime()
        try:
            daemon.run()
        except can.CanInterfaceNotImplementedError as error:
            # An unknown interface name is a configuration error (exit 2), not a fault.
            raise ConfigError([Problem(str(config.path), "bus.interface", str(error))]) \
                from None
        except (can.CanError, OSError, ValueError) as error:
            raise BusOpenError(config, error) from error
    finally:
        notifier.close()
    return 0


def _compile_beside_the_signals(compile_all: Callable[[], None]) -> None:
    """Run ``compile_all`` on a thread of its own while the main thread waits for it.

    A signal's handler runs on the main thread, between two of its bytecodes, and numba's
    compiler spends tens of seconds in single calls into LLVM: compiled on the main thread, a
    stop would wait for them. A stop during the compile ends the process at once (exit 0, as
    any stop during start-up), without waiting for the compiling thread.
    """
    failure: list[BaseException] = []

    def work() -> None:
        try:
            compile_all()
        except BaseException as error:  # handed to the main thread, raised there
            failure.append(error)

    worker = threading.Thread(target=work, name="mu-can-compile", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.1)
    except StopDuringStartUp:
        _log.info("stopped during start-up")
        logging.shutdown()
        os._exit(0)
    if failure:
        raise failure[0]


class BusOpenError(OSError):
    """The configured bus cannot be opened at start (exit 1: the cause may pass, e.g. an
    interface not up yet, and systemd restarts the daemon).

    Its one line names the interface and channel with their config keys and file, and the
    cause, e.g. ``cannot open bus socketcan:can0 (bus.interface, bus.channel in car.yaml):
    [Errno 97] Address family not supported by protocol (no AF_CAN: ...)``.
    """

    def __init__(self, config: Config, error: Exception) -> None:
        interface = config.bus.get("interface", "python-can's default")
        channel = config.bus.get("channel", "python-can's default")
        cause = str(error).replace("\n", " ")
        if isinstance(error, OSError) and error.errno == errno.EAFNOSUPPORT:
            cause += (" (no AF_CAN sockets here: load the can and can_raw kernel modules, or "
                      "allow AF_CAN in the unit's RestrictAddressFamilies=)")
        super().__init__(f"cannot open bus {interface}:{channel} (bus.interface, bus.channel in "
                         f"{config.path}): {cause}")
