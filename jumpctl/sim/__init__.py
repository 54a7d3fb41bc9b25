"""Simulation: the plant and its integrator, the one hybrid contact loop, the scenarios on it.

:mod:`.hybrid` is the loop (events as guard + reset: link activation, heel-off, take-off, heel
strike, touchdown); the robot's squat jump (:mod:`.robot`), the human jump (:mod:`.human`, its
start and reference in :mod:`.human_start`) and the landing (:mod:`.landing`) are thin set-ups
on it over the same plant (:mod:`.plant`); :mod:`.summary` holds the metrics over a run's arrays
and the robot's ``summary.json``.
"""
