"""``python -m myotendon``: the ``myotendon`` command."""

from myotendon.cli import main

if __name__ == "__main__":
    main(prog_name="myotendon")
