"""Scenes, the two-arm station, task diagrams and the command line."""
