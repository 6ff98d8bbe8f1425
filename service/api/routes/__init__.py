"""One module per resource: simulations, jobs, health."""
