"""Collision geometry and checking: conservative sphere covers, the batched broad phase and
FCL narrow phase over a scene's arms, boxes and movable objects.

Knows scenes and configurations, nothing about time, tasks or sequences.
"""
