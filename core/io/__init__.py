"""Files in and out: scenario files (load and validate), authoring edits, stippling a picture
into dots, and the exports (plan.json, trajectories.csv, the meshcat animation).

Reads and writes `core.model` data only; never plans.
"""
