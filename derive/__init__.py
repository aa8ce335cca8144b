"""hybrid8: symbolic derivations of the 8-DOF hybrid manipulator and the generator of its C and
NumPy code. See the README for the layout and the data flow."""

__version__ = "0.1.0"
