"""`python -m agents.tiago`: the tiago agent (see agents/run.py)."""

from agents.tiago.config import CONFIG
from agents.run import command

if __name__ == "__main__":
    command(CONFIG)()
