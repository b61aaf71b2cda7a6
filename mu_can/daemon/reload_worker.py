"""The child process of a SIGHUP reload: load and check a configuration, hand it back pickled.

``python -m mu_can.daemon.reload_worker CONFIG`` reads the YAML and parses its DBC files (seconds
of CPU for a large car DBC), builds a :class:`~mu_can.loop.pipeline.Pipeline` from the result to
prove that it constructs, and writes one pickled :class:`~mu_can.daemon.reload.Outcome` to
stdout. All that work holds this process's GIL, not the daemon's. It always exits 0 after
writing an outcome; anything else (killed, crashed before writing) is the parent's to report.

Only the messages the pipeline uses cross back: a car DBC's thousands of other messages would
cost the daemon's loop hundreds of milliseconds to unpickle (0.4 s for 2,000 messages) against
under a millisecond for the handful it decodes and sends.
"""

from __future__ import annotations

import dataclasses
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path

from mu_can.config import Config, load_config
from mu_can.config.schema import OUTPUT_MESSAGES
from mu_can.daemon.reload import Outcome
from mu_can.decoding.layout import Layout
from mu_can.errors import ConfigError
from mu_can.loop.pipeline import Pipeline


def used_messages_only(config: Config) -> Config:
    """``config`` with a database of the bound and the output messages only, ``bus`` a dict."""
    names = {binding.message for binding in config.bindings} | set(OUTPUT_MESSAGES)
    database = Layout(tuple(m for m in config.database.messages if m.name in names))
    return dataclasses.replace(config, database=database, bus=dict(config.bus))


def check(path: Path) -> Outcome:
    """Load ``path`` and build the pipeline the daemon would build from it.

    Every error is an outcome, not an exception: the configuration's own problems one line
    each, anything unexpected as its type and message.
    """
    try:
        config = used_messages_only(load_config(path))
        Pipeline(config)
    except ConfigError as error:
        return Outcome(None, tuple(str(p) for p in error.problems))
    except Exception as error:  # whatever a constructor raises refuses the reload
        return Outcome(None, (f"{path}: {type(error).__name__}: {error}",))
    return Outcome(config, ())


def main(argv: Sequence[str] | None = None) -> int:
    """Write the pickled :class:`Outcome` for the configuration named in ``argv``; 0."""
    args = sys.argv[1:] if argv is None else list(argv)
    channel = sys.stdout.buffer
    # Whatever a library prints while loading must not end up inside the pickle.
    sys.stdout = sys.stderr
    outcome = check(Path(args[0]))
    channel.write(pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL))
    channel.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
