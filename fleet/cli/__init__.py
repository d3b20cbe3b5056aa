"""The typer commands of ``btfleet``, one module per command family, with their shared options.

The process packages stay free of typer: each command here parses and checks its options, then calls the
package's own entry function. The top-level ``cli.py`` only assembles these into one app.
"""
