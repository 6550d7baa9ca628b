"""Campaigns: one scenario over many seeds, plant draws, currents and parameter values.

``spec``: the campaign file (``auv sweep SPEC.yaml``) and its expansion into runs;
``runner``: each run as its own process (one sitl + autopilot pair pinned to one
core) on a Dask cluster; ``table``: the result table (Parquet, CSV), the journal
``--resume`` reads, and the summary per grid cell; ``plots``: one PNG per criterion.
docs/CAMPAIGNS.md is the user's guide.
"""
