"""Running the node system: domain leases, in-process graphs, processes (used by tools and tests)."""
