"""Send a script's output to its Snakemake log (imported first by every script)."""
import contextlib
import sys


@contextlib.contextmanager
def logged(snakemake):
    with open(snakemake.log[0], "w") as fh, contextlib.redirect_stdout(fh), contextlib.redirect_stderr(fh):
        try:
            yield
        except Exception:
            import traceback

            traceback.print_exc(file=fh)
            raise
