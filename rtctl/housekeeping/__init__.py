"""The housekeeping process of ``rtctl run``: the logger, the status line, the HMI and web bridges.

See :mod:`rtctl.scan.handoff` (the scan's side) and :mod:`rtctl.housekeeping.process`.
"""
