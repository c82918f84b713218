"""Design before the loop: Riccati solutions, Q/R selection, tuning.  Never imported by the scan path."""
