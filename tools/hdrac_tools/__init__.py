"""The Python side of hdrac: reading logs, metrics, plots, the launcher (and its harness) and lcm-spy."""
