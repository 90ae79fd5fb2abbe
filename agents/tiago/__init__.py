"""The PAL TIAGo: see config.py."""
