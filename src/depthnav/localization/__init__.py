"""Localization: pose sources behind one protocol (:mod:`depthnav.localization.protocol`).

Kept small on purpose: import the modules (``protocol``, ``sim_pose`` ...) directly.
"""
