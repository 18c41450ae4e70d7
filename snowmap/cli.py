"""Command line: ``snowmap point | wheel | map | run | route | demo | figures | validate |
vehicles``.

Each sub-command lives in :mod:`snowmap.commands` as a module with ``add_parser`` and
``run``; this file only wires them together and turns user errors into one line and exit 2
(1 when the output folder failed, e.g. a full disk), and SIGTERM / SIGHUP into the clean
stop of Ctrl-C (exit 128 + the signal number).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import logging
import os
import signal
import sys
import warnings

from snowmap import __version__
from snowmap.engine.memory import reuse_freed_memory
from snowmap.errors import SnowmapWarning, UserError

COMMANDS = ("point", "wheel", "map", "run", "route", "demo", "figures", "validate", "vehicles")


EPILOG = """examples:
  snowmap point --vehicle hemtt --depth 0.3 --density 250 --chains
  snowmap wheel --rover frostyboy --snow poorly-bonded --json
  snowmap run configs/scenarios/lakes-hemtt-lidar.toml --overwrite
  snowmap route out/lakes-hemtt-lidar --from 320700,4164500 --to 324750,4160950
  snowmap demo
"""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (and exit code 2), like ours."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Epilogs as written; every option's help ends with its default, and with its choices
    where a metavar hides them."""

    def _format_action(self, action):
        if not action.help and action.option_strings:
            action.help = " "  # an option without help still shows its default
        return super()._format_action(action)

    def _get_help_string(self, action):
        text = (action.help or "").strip()
        if (action.choices is not None and action.metavar is not None
                and "%(choices)" not in text
                and not isinstance(action, argparse._SubParsersAction)):
            text += (" " if text else "") + "(choices: %(choices)s)"
        default = action.default
        if (action.option_strings and "default" not in text.lower() and default is not None
                and default is not False and default is not argparse.SUPPRESS
                and default not in ([], ())):
            text += (" " if text else "") + "(default: %(default)s)"
        return text

    def _expand_help(self, action):
        params = dict(vars(action), prog=self._prog)
        if action.choices is not None:
            params["choices"] = ", ".join(map(str, action.choices))
        params = {k: getattr(v, "__name__", v) for k, v in params.items()
                  if v is not argparse.SUPPRESS}
        return self._get_help_string(action) % params


class _StderrHandler(logging.Handler):
    """Log lines on stderr, through tqdm so that a progress bar is not torn."""

    def emit(self, record):
        from tqdm import tqdm

        try:
            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001 - logging must never raise
            self.handleError(record)


def configure_logging(verbosity: int) -> None:
    """Warnings always; ``-v`` adds what the run does (resampling, density and slope
    sources, extrapolation), ``-vv`` the debug details."""
    logger = logging.getLogger("snowmap")
    for handler in [h for h in logger.handlers if isinstance(h, _StderrHandler)]:
        logger.removeHandler(handler)
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("snowmap: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING if verbosity <= 0 else
                    logging.INFO if verbosity == 1 else logging.DEBUG)


VERBOSE_HELP = "say what the run does (-vv: debug details)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="snowmap", epilog=EPILOG, formatter_class=HelpFormatter,
        description="Vehicle mobility over snow: point queries, wheel design and speed/NOGO maps.")
    parser.add_argument("--version", action="version", version=f"snowmap {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help=VERBOSE_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"snowmap.commands.{name}")
        module.add_parser(sub)
        command = sub.choices[name]
        command.formatter_class = HelpFormatter
        # Also after the command (snowmap run x.toml -v); SUPPRESS keeps a -v given before it.
        command.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                             help=VERBOSE_HELP)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that a run cleans up the same way."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):
    raise Terminated(signum)


@contextlib.contextmanager
def _stop_signals_interrupt():
    """SIGTERM and SIGHUP (kill, a closed terminal, a batch system's cancel) stop the run
    as Ctrl-C does: the staged outputs are removed and nothing is committed."""
    signums = [s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
               if s is not None]
    try:
        previous = {s: signal.signal(s, _terminate) for s in signums}
    except ValueError:  # not the main thread: leave the signals alone
        previous = {}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    if issubclass(category, SnowmapWarning):
        print(f"snowmap: warning: {message}", file=sys.stderr)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    """The ``snowmap`` command; ``argv`` None: this process's own command line."""
    warnings.showwarning = _show_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    whole_process = argv is None
    if whole_process:
        # The imports' objects (numba's, rasterio's: about 70 thousand) live until the
        # process ends: frozen, the cyclic collector no longer walks them during the run;
        # frozen again before the exit (matplotlib's too), nothing is left to collect
        # there, which took 0.5-0.8 s after a map. The allocator keeps freed windows.
        gc.freeze()
        reuse_freed_memory()
    try:
        with _stop_signals_interrupt():
            return int(args.func(args) or 0)
    except UserError as exc:
        print(f"snowmap: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", 2)
    except Terminated as exc:
        print(f"snowmap: terminated ({signal.Signals(exc.signum).name})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("snowmap: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. `snowmap point ... --json | head`): not an error.
        # Point stdout at devnull so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if whole_process:
            gc.freeze()


if __name__ == "__main__":
    sys.exit(main())
