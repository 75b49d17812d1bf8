"""TODO"""
from mjcplan.cli.commands import main  # noqa: F401
