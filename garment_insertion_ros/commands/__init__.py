"""Subcommands of the ``garment-insertion`` CLI, one module each (see ``cli.py``)."""
