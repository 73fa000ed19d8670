"""The Python side of hdrac: reading lcm-logger logs, metrics, plots, the launcher and lcm-spy."""
