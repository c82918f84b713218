"""A user's own machine, written as a user writes it against ``rtctl.api`` only: a tank, its PI level loop,
and a line-protocol link to a level transmitter and pump drive (the device, :mod:`line_device`, on loopback).

The three plugin modules import nothing of rtctl but :mod:`rtctl.api` and nothing of each other, so the same
files serve as a package's modules (:func:`tests.user_code.package.write_package`) and as ``./file.py:attr``
references beside a profile (:func:`tests.user_code.package.write_folder`).
"""
