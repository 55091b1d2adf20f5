"""Exports of sweep results to other tools' formats (`ompl_db`: OMPL's benchmark database)."""
