"""Collision geometry and checking: conservative sphere covers, the batched broad phase and
FCL narrow phase over a scene's arms, boxes and movable objects (`checker`), motions checked
coarse to fine (`edges`), and the worlds the planners query: one arm in configuration x time
among a plan's moving arms, or alone in the static scene (`worlds`).

Knows scenes, configurations and trajectories; nothing about tasks or sequences.
"""
