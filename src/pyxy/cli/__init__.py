"""The ``pyxy`` command line: ``pyxy VERB [options]`` (also ``python -m pyxy``).

Data flow::

    argv --core.main()--> the verb named in argv --core.COMMANDS[verb]: its module, imported now
         --core.build_parser(load=[verb])--> argparse.Namespace (verb + common flags)
         --> Console (stdout: results, stderr: messages)
         --VERBS[verb].run(args, console)--> exit code
    UsageError / PyxyError --main()--> one line on stderr, exit 2

``pyxy --help`` lists every verb from the summaries in
:data:`~pyxy.cli.core.COMMANDS` and imports no verb module; ``pyxy VERB``
imports that verb's module only (as pip's ``commands/__init__.py`` does).
Imports run one way: ``pyxy.cli`` uses the library; the library never
imports ``pyxy.cli``.

Layout:

- the core: :mod:`~pyxy.cli.console` (:class:`Console`, :class:`UsageError`),
  :mod:`~pyxy.cli.core` (the verb table, :func:`verb`, :func:`build_parser`,
  :func:`main`);
- helpers the verbs share, by subject: :mod:`~pyxy.cli.options` (options
  with one name and help in every verb), :mod:`~pyxy.cli.images` (image
  files in and out), :mod:`~pyxy.cli.sources` (image, video or camera
  frames), :mod:`~pyxy.cli.outputs` (``--out`` checked before any work),
  :mod:`~pyxy.cli.signature_files` (``--signatures`` as JSON or a PixyMon
  ``.prm``), :mod:`~pyxy.cli.processors` (frames to blocks in both formats);
  drawing is the library's :mod:`pyxy.draw`, which the studio uses too;
- one module per verb: ``demo``, ``camera``, ``convert``, ``export_c``,
  ``studio``, ``teach`` (``--firmware``: ``teach_firmware``), ``track``,
  ``emulate`` (Pixy1 protocols: ``emulate_chirp``), ``line_demo``, ``decode``.

Conventions (``design/cli.md``), shared by every verb:

- stdout carries results: a table for people, or with ``--json`` one JSON
  object per line (``{"type": ...}``); stderr carries messages, and
  ``--quiet`` / ``--verbose`` make it quieter or chattier.
- Exit codes: 0 success; 1 the input was processed but something asked for
  failed; 2 bad usage or an unreadable input, reported as one line naming
  the argument, with a hint. A traceback is printed only with ``--verbose``.
- Options meaning the same thing have the same name and help in every verb:
  they are added by the ``add_*_option`` helpers in :mod:`~pyxy.cli.options`.

Adding a verb is one new file and one line:

1. ``src/pyxy/cli/<verb>.py`` with ``_<verb>_arguments(parser)`` adding its
   options and a function ``(args, console) -> int`` decorated with
   :func:`verb` (description and examples for its ``--help``). Import heavy
   or platform-specific modules inside the function, not at the top.
2. A line in :data:`~pyxy.cli.core.COMMANDS`: the verb's name, its module
   and its one-line summary for ``pyxy --help``.

Raise :class:`UsageError` for anything the user can fix; let
:class:`~pyxy.PyxyError` from the library propagate (it becomes exit 2 as
well). ``tests/test_cli_layout.py`` checks that every line of the table
names a module that registers that verb.
"""

from pyxy.cli.console import Console, UsageError
from pyxy.cli.core import COMMANDS, VERBS, Command, Verb, build_parser, load_verb, main, verb

__all__ = ["COMMANDS", "VERBS", "Command", "Console", "UsageError", "Verb", "build_parser", "load_verb", "main", "verb"]
