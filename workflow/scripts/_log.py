"""Send a script's output to its Snakemake log (imported first by every script).

A refused input (a run file that is not a usable record, a bad parameter) is one line in the log,
with no traceback: its message names the file or parameter and what to do. Anything else keeps its
traceback. Either way the exception is re-raised, so the job fails.
"""
import contextlib
import sys


def _one_line_errors():
    from hopper_sim.errors import ParameterError
    from hopper_sim.io.run_checks import RunFileError

    return (RunFileError, ParameterError)


def _one_line_hook(kind, exc, tb, _default=sys.excepthook):
    if isinstance(exc, _one_line_errors()):
        print(f"error: {exc}", file=sys.stderr)
    else:
        _default(kind, exc, tb)


@contextlib.contextmanager
def logged(snakemake):
    with open(snakemake.log[0], "w") as fh, contextlib.redirect_stdout(fh), contextlib.redirect_stderr(fh):
        try:
            yield
        except Exception as exc:
            if isinstance(exc, _one_line_errors()):
                print(f"error: {exc}", file=fh)
                sys.excepthook = _one_line_hook  # and one line, not a traceback, on the console
            else:
                import traceback

                traceback.print_exc(file=fh)
            raise
