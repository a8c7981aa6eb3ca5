"""``python -m app``: the ``vibring`` command line.

Guarded: importing this module (as any URL or tool might) runs nothing.
"""

if __name__ == "__main__":
    import sys

    from app.cli import main

    sys.exit(main())
