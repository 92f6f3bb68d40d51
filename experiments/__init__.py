"""Runners, the paper reproduction and the command-line interface."""
