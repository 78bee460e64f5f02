"""The subcommands of the ``tfcosim`` command line, one module each. Every
module has ``HELP`` (one line for ``tfcosim --help``), ``add_arguments(parser)``
and ``main(args) -> exit status``; :mod:`tfcosim.cli` imports only the one
that runs (so ``tfcosim --help`` and ``tfcosim run`` load nothing else)."""
