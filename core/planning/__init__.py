"""From tasks to motions for one (task, robot) pair: inverse kinematics, which robot reaches
which task, and the task planner (approach, pick, place, escape, fallback).
"""
