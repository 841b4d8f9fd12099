"""krpm_ros: the optimal resolved rate law (weighted pseudo-inverse) for redundant arms."""
