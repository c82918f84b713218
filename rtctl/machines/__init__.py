"""The seeds' scenarios and their metric tables, one module per machine (``profile.experiments``)."""
