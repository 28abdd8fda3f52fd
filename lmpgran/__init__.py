"""lmpgran: Awazu's driven 2D granular pipe in LAMMPS, with analyses and a NumPy reference."""

__version__ = "0.1.0"
