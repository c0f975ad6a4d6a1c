"""`python -m salamuscle` runs the command line."""

from salamuscle.cli import app

app(prog_name="salamuscle")
