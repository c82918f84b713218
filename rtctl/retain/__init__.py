"""Retained values: what a profile's ``retain:`` names survives a restart of ``rtctl run``.

:mod:`rtctl.retain.file` is the file (format, checksum, atomic write, strict
read); :mod:`rtctl.retain.store` checks the names against the program, restores
them all or nothing at the start and writes them, off the scan, at every
applied online change and at the stop.  See docs/retain.md.
"""
