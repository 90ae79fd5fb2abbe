"""`python -m agents.yumi`: the yumi agent (see agents/run.py)."""

from agents.yumi.config import CONFIG
from agents.run import command

if __name__ == "__main__":
    command(CONFIG)()
