"""Thin command-line stages: read artifacts, call the algae library, write artifacts."""
