"""The ``tfcosim`` command line: one parser that dispatches to subcommands.

Each subcommand is a module with ``add_arguments(parser)`` and
``main(args) -> exit status``: the built-in ones in :data:`COMMANDS`
(:mod:`tfcosim.commands` and :mod:`tfcosim.studies`), others registered by
an installed package under the entry-point group ``tfcosim.commands``
(``bench``: the benchmark suite in ``benchmarks/``, a tool on top of
tfcosim that tfcosim itself does not import). Only the module of the
subcommand that runs is imported, so ``tfcosim --help`` is instant and
``tfcosim run`` loads nothing it does not use.

Library code raises typed errors; only this module prints them (one line)
and turns them into exit codes: 2 bad input, 3 a failed run, 128 + the
signal when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).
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
EXIT_INTERRUPTED = 130      #: SIGINT; SIGTERM 143, SIGHUP 129 (128 + the signal number)

#: built-in subcommands: name -> (module, one line of help), in the order ``--help`` lists them
COMMANDS: Dict[str, Tuple[str, str]] = {
    "build": ("tfcosim.commands.build", "build the four FMUs and build/terrain_following.ssp"),
    "validate": ("tfcosim.commands.validate", "run fmpy's validation on the built FMUs"),
    "run": ("tfcosim.commands.run", "run a mission (default: the paper's Table 3 mission)"),
    "simulate": ("tfcosim.commands.simulate", "run any SSP 1.0 system of FMI 2.0 co-simulation FMUs"),
    "study": ("tfcosim.studies", "paper studies and sweeps"),
    "report": ("tfcosim.commands.report", "one interactive HTML report for one or several run folders"),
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


def _load(module: str):
    try:
        return importlib.import_module(module)
    except ImportError:      # an optional part that is not installed: the command is left out
        return None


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
        module = _load(mod) if (wanted or text is None) else None
        if (wanted or text is None) and module is None:
            continue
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
    parser = build_parser(_command_of(argv))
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
    except (ValueError, KeyError, FileNotFoundError, OSError) as e:
        print(f"tfcosim {args.command}: {_one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - a bug must still end in one line and a status
        if os.environ.get("TFCOSIM_TRACEBACK"):
            raise
        print(f"tfcosim {args.command}: internal error: {type(e).__name__}: {_one_line(e)} "
              "(set TFCOSIM_TRACEBACK=1 for the traceback)", file=sys.stderr)
        return EXIT_RUN_FAILED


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
    master = sys.modules.get("tfcosim.master")      # no FMU can have been loaded without it
    if master is not None and master.fmus_were_loaded():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    sys.exit(main())
