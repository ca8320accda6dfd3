"""`python -m aclight` and the `aclight` command: ``aclight.cli.main``, started without the
cyclic garbage collector's passes over the modules it imports."""

import gc


def main() -> None:
    """Import the command line with the collector paused, move what the imports made out of
    its reach (``gc.freeze``: module objects live as long as the process and form no garbage),
    then run the command with collection on as usual."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        from .cli import main as cli_main
    finally:
        gc.freeze()
        if enabled:
            gc.enable()
    cli_main()


if __name__ == "__main__":
    main()
