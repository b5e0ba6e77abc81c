"""Coordinative Merging Control (CoMC) of connected and automated vehicles at a freeway
on-ramp, in Eclipse SUMO (see README.md and ``shared/comc-spec.md``).

Modules: ``plan`` (the optimiser), ``scenario``, ``site``, ``vehicles``, ``demand``,
``session`` (libsumo), ``controller``, ``measure``, ``run``, ``report``, ``plots``.
"""
