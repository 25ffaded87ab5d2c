"""Checkers explore and report: campaigns, traces and the command-line tools."""
