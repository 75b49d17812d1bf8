"""TODO"""
from mjcplan.cli.parser import main  # noqa: F401
