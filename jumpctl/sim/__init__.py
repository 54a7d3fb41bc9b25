"""Simulation: the plant and its integrator, the hybrid contact loop, the scenarios on it.

The robot's squat jump (:mod:`.robot`), the human jump (:mod:`.human`) and the landing
(:mod:`.landing`) are set-ups on the same plant (:mod:`.plant`); :mod:`.summary` turns a run's
log into ``summary.json``.
"""
