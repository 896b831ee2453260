"""The independent verifier: re-checks a plan (and the exported CSV) for collisions, task
completion and every joint limit with its own sampling and its own FCL scene.

Imports only `core.model` (an import-linter contract keeps it that way), so a planner bug
cannot hide in code the verifier shares with it.
"""
