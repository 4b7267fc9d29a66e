"""Thin command-line layer: parse, wire, print. Library entry points do the work."""
