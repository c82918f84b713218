"""Robustness campaigns and parameter sweeps: many closed-loop simulations of a profile, in parallel.

``spec`` reads and validates a campaign file, ``trials`` expands it into a
reproducible stream of trials, ``runner`` runs one trial (on a worker, with
the set-up cached per configuration), ``metrics`` scores it, ``engine`` runs
trials (on worker processes here, ``pool``, or with ``--scheduler`` on a Dask
cluster), ``results`` streams rows into Parquet, ``summary`` prints the table
and draws the figures.  ``rtctl campaign SPEC.yaml`` ties them together.
"""
