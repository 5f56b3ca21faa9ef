"""Autopilots (pure computation): the gain-scheduled PID baseline and the SMC/SMDO design.

Both implement :class:`flightctl.autopilot.base.Autopilot` and see the same state, guidance
commands and allocator; only the autopilot differs between the runs of a comparison.
"""
