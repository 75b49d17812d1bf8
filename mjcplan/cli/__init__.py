"""The ``mjcplan`` command line.

    mjcplan demo                      run on tatami_flip with the defaults (the README's main job)
    mjcplan check SCENE [--out P.png] can the task be attempted? contact, rest, grasps by outcome, advice
    mjcplan run SCENE [--remove NAME|none]  plan, optimise, replay with and without the table, logs in logs/
    mjcplan plan SCENE --out P.npz    plan only, to a plan file
    mjcplan scenes                    the built-in tasks (SCENE is one of their names or an MJCF file)
    mjcplan replay P.npz [--remove table] [--torque-limits enforced|reported] [--log L.mcap]
    mjcplan inspect L.mcap [L2.mcap] [--plot out.png] [--csv out.csv]
    mjcplan render P.npz|L.mcap --out film.png
    mjcplan render-scenes [--out D]   start/goal pictures of the built-in tasks (mjcf/README.md's: --out mjcf/images)
    mjcplan bench thickness [--executor local|dask[://ADDRESS]|ray[://ADDRESS]] | components [...]
    mjcplan --version;  -v / -vv (the library's log, logger "mjcplan") and -q (errors only, no bars) anywhere

Errors a user can cause print one line (``mjcplan: error: ...``) and exit 2; no traceback. Every argument
is checked before any work starts (the scene loaded, then ``--remove`` against its bodies, the output
paths against directories), and a run takes an exclusive lock on each output it will write
(:class:`mjcplan.atomic.OutputLock`): a second run writing the same files is refused, in one line.
SIGTERM and SIGHUP end a run as Ctrl-C does (exit 128 + the signal's number), partial files removed. An
error writing a file (a full disk) is one line too.

Modules: :mod:`~mjcplan.cli.parser` (the parser and :func:`main`), :mod:`~mjcplan.cli.arguments` (checks shared
by the commands), :mod:`~mjcplan.cli.progress` (bars and the log), :mod:`~mjcplan.cli.plan_commands` and
:mod:`~mjcplan.cli.view_commands` (the commands).
"""

from mjcplan.cli.parser import main  # noqa: F401
