"""Jinja2 templates of the LAMMPS decks (a data package: no code)."""
