"""The ``crane-servo`` subcommands, one module each.

Every public module here has ``register(sub)``, which adds its subcommand(s) to the
``argparse`` sub-parsers and sets ``func`` (``args -> exit code``); :mod:`crane_servo.cli`
finds them by name, so a new command is a new file.
"""
