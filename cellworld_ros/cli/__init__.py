"""The ``cellworld`` command: one console script with a subcommand per job (see main.py)."""
