"""The ABB YuMi (IRB 14000): see config.py."""
