"""Comparison planners ("peers"): grid A* (numpy only) and OMPL's sampling planners (the
optional `ompl` package, imported only inside their `plan` calls)."""
