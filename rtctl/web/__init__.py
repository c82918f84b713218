"""The web dashboard of ``rtctl run --web [HOST:]PORT``: live trends, scan statistics, online parameters, stop.

``dashboard``  the executor housekeeper and its bridge thread (runtime process)
``feed``       the scan's never-waiting hand-off: a preallocated ring of rows
``endpoint``   the web process (uvicorn), fed over one pipe
``hub``        the web process's state: history, live pages, changes in flight
``frames``     trend samples for the pages as binary float64 blocks
``app``        the HTTP routes (Starlette) and security headers
``security``   Host, Origin, session-token and write-token rules
``latency``    the wake-up latency distribution shown on the page
``address``    ``[HOST:]PORT`` and loopback
``static/``    the page, its script and style, and uPlot (npm ``uplot`` 1.6.32, MIT, ``uPlot.LICENSE``)

Needs the ``web`` extra (``pip install 'rtctl[web]'``: Starlette, uvicorn).
"""
