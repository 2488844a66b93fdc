"""Sub-commands of ``handover``: one module each, with ``register(subparsers)``.

A module's ``register`` adds a parser with ``help``, a description with examples
(``formatter_class=argparse.RawDescriptionHelpFormatter``) and sets ``func`` to a
callable ``(args) -> int`` (the exit status).
"""
