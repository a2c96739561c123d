"""The research workflow around the algorithms: training (own trainer and the rl-zoo3 bridge),
evaluation on held-out scenarios, figures, videos, experiment grids and the command line.

The algorithms never import this package; it imports them.
"""
