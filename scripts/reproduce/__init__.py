"""Sections of scripts/reproduce_paper.py: one module per part of the paper (see common.py for
the interface every section module follows)."""
