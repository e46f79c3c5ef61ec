"""The LIGGGHTS engine: deck rendering (what to run) and the profile (how to run it)."""
