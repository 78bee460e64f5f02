"""The ``tfcosim`` command line: one parser that dispatches to subcommands.

Each subcommand is a module with ``add_arguments(parser)`` and
``main(args) -> exit status``: the built-in ones in :data:`COMMANDS`
(:mod:`tfcosim.commands` and :mod:`tfcosim.studies.paper`), others registered by
an installed package under the entry-point group ``tfcosim.commands``
(``bench``: the benchmark suite in ``benchmarks/``, a tool on top of
tfcosim that tfcosim itself does not import). Only the module of the
subcommand that runs is imported, so ``tfcosim --help`` is instant and
``tfcosim run`` loads nothing it does not use.

Library code raises typed errors; only this module prints them (one line)
and turns them into exit codes: 2 bad input (:data:`BAD_INPUT`: the
project's :class:`~tfcosim.util.errors.BadInput` family, the physics'
parameter and seabed errors, a path that does not exist or cannot be
read), 3 a failed run, 4 an unsafe one, 70 an internal error (anything
else: a bug, reported with a hint to ``TFCOSIM_TRACEBACK=1``), 128 + the
signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP). A built-in
subcommand whose module fails to import is an internal error too, never a
command missing from ``--help``.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Dict, Optional, Tuple

__all__ = ["main", "entry", "build_parser", "COMMANDS", "PLUGIN_GROUP"]

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_INTERNAL = 70          #: a bug (sysexits' EX_SOFTWARE)
EXIT_INTERRUPTED = 130      #: SIGINT; SIGTERM 143, SIGHUP 129 (128 + the signal number)

#: built-in subcommands: name -> (module, one line of help), in the order ``--help`` lists them
COMMANDS: Dict[str, Tuple[str, str]] = {
    "build": ("tfcosim.commands.build", "build the four FMUs and build/terrain_following.ssp"),
    "validate": ("tfcosim.commands.validate", "run fmpy's validation on the built FMUs"),
    "run": ("tfcosim.commands.run", "run a mission (default: the paper's Table 3 mission)"),
    "simulate": ("tfcosim.commands.simulate", "run any SSP 1.0/2.0 system of FMI 2.0/3.0 FMUs (co-simulation or model exchange)"),
    "study": ("tfcosim.studies.paper", "paper studies and sweeps"),
    "report": ("tfcosim.commands.report", "one interactive HTML report for one or several run folders"),
    "cache": ("tfcosim.commands.cache", "list the per-user build cache, or prune it to a size bound"),
}
#: entry-point group of subcommands from other packages (value: a module with
#: ``add_arguments``, ``main`` and a one-line ``HELP``)
PLUGIN_GROUP = "tfcosim.commands"


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Defaults in the help text (only where there is one)."""

    def _get_help_string(self, action):
        if action.default in (None, False, [], argparse.SUPPRESS) or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def _version() -> str:
    """The package's version (a constant: reading the installed metadata
    costs about 0.1 s of start-up)."""
    from . import __version__
    return __version__


def _plugins() -> Dict[str, str]:
    """Subcommands registered by installed packages: name -> module."""
    try:
        from importlib.metadata import entry_points
        return {ep.name: ep.value.split(":")[0] for ep in entry_points(group=PLUGIN_GROUP)
                if ep.name not in COMMANDS}
    except Exception:  # noqa: BLE001 - broken metadata must not break the built-in commands
        return {}


def _bad_input() -> tuple:
    """The exception types that mean bad input (one line, exit 2)."""
    from tfcosim_physics._params import ParameterError
    from tfcosim_physics.seabed.base import SeabedError

    from .util.errors import BadInput
    return (BadInput, ParameterError, SeabedError, FileNotFoundError, PermissionError, IsADirectoryError,
            NotADirectoryError)


class _Unavailable:
    """A plugin subcommand whose package cannot be imported: listed in
    ``--help`` with the reason, and running it says why (exit 2)."""

    def __init__(self, name: str, error: BaseException):
        self.HELP = f"(unavailable: {_one_line(error)})"
        self._why = f"tfcosim {name}: unavailable: {type(error).__name__}: {_one_line(error)}"

    def add_arguments(self, parser) -> None:
        parser.add_argument("rest", nargs=argparse.REMAINDER)

    def main(self, args) -> int:
        print(self._why, file=sys.stderr)
        return EXIT_BAD_INPUT


def _load(name: str, module: str, builtin: bool):
    """The subcommand's module. A built-in one that fails to import raises
    (an internal error: the installation is broken); a plugin that does is
    kept in the parser as unavailable, with the reason."""
    if builtin:
        return importlib.import_module(module)
    try:
        return importlib.import_module(module)
    except Exception as e:  # noqa: BLE001 - a broken plugin must not hide the built-in commands
        return _Unavailable(name, e)


def build_parser(command: Optional[str] = None) -> argparse.ArgumentParser:
    """The parser; ``command``: the subcommand about to run (only its module
    is imported and its options added; None: every subcommand's)."""
    p = argparse.ArgumentParser(
        prog="tfcosim", allow_abbrev=False, formatter_class=_Help,
        description="Terrain-following AUV co-simulation (four FMI 2.0 FMUs, SSP 1.0, multirate fmpy master).",
        epilog="`tfcosim run` with no option builds what is missing and runs the paper's Table 3 mission.")
    p.add_argument("--version", action="version", version=f"tfcosim {_version()}")
    sub = p.add_subparsers(dest="command", required=True,
                           parser_class=lambda **kw: argparse.ArgumentParser(
                               allow_abbrev=False, formatter_class=_Help, **kw))
    table = {name: (mod, text) for name, (mod, text) in COMMANDS.items()}
    if command is None or command not in table:
        for name, mod in _plugins().items():
            table[name] = (mod, None)
    for name, (mod, text) in table.items():
        wanted = command is None or command == name
        module = _load(name, mod, name in COMMANDS) if (wanted or text is None) else None
        if text is None:
            text = getattr(module, "HELP", name)
        s = sub.add_parser(name, help=text, description=getattr(module, "DESCRIPTION", None))
        if wanted:
            module.add_arguments(s)
            s.set_defaults(execute=module.main)
    return p


def _command_of(argv) -> Optional[str]:
    """The subcommand named in ``argv`` (the first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    for i in range(len(argv) - 1):   # `--start -400,-400`: a negative X is a value, not an option
        if argv[i] in ("--start", "--goal") and argv[i + 1][:2].lstrip("-")[:1].isdigit():
            argv[i:i + 2] = [f"{argv[i]}={argv[i + 1]}", ""]
    argv = [a for a in argv if a != ""]
    command = _command_of(argv) or "?"
    try:
        parser = build_parser(None if command == "?" else command)
    except Exception as e:  # noqa: BLE001 - a built-in command that cannot load is a bug
        return _internal_error(command, e)
    args, extra = parser.parse_known_args(argv)
    if extra:   # the subcommand's usage, not the top-level one
        subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        subs.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return args.execute(args)
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", None)
        what = "interrupted" if signum is None else f"interrupted by signal {signum}"
        print(f"tfcosim {args.command}: {what}", file=sys.stderr)
        return 128 + (signum or 2)
    except Exception as e:  # noqa: BLE001 - every error ends in one line and a status
        if isinstance(e, _bad_input()):
            print(f"tfcosim {args.command}: {_one_line(e)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return _internal_error(args.command, e)


def _internal_error(command: str, e: BaseException) -> int:
    """A bug: one line with the exception's type, exit 70 (the traceback with
    ``TFCOSIM_TRACEBACK=1``)."""
    if os.environ.get("TFCOSIM_TRACEBACK"):
        raise e
    print(f"tfcosim {command}: internal error: {type(e).__name__}: {_one_line(e)} "
          "(set TFCOSIM_TRACEBACK=1 for the traceback)", file=sys.stderr)
    return EXIT_INTERNAL


def _one_line(e: BaseException) -> str:
    """The first line of an exception's message (KeyError quotes removed)."""
    text = str(e).strip()
    msg = text.splitlines()[0] if text else type(e).__name__
    return msg.strip("'\"") if isinstance(e, KeyError) else msg


def entry() -> None:
    """Console-script entry point: :func:`main`, then exit.

    pythonfmu 0.7's runtime finalises its embedded interpreter state from
    C++ static destructors; after an FMU failed (fmi2Fatal) that teardown
    has been seen to abort the process with a heap error *after* our
    one-line message and files were complete (docs/fmus.md). Once an FMU
    was loaded we therefore flush and leave with ``os._exit``, so the exit
    status is ours. Every result file is closed by then (atomic writes).
    """
    code = main()
    master = sys.modules.get("tfcosim.cosim.master")      # no FMU can have been loaded without it
    if master is not None and master.fmus_were_loaded():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    sys.exit(main())
