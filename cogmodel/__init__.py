"""cogmodel: symbolic, geometric and physical planning of block re-configuration, fitted to people.

Stages, each a subpackage that imports only from those before it:
scene -> symbolic -> geometry -> physics -> model (costs, choice, variants) -> fitting -> report.
"""

__version__ = "0.1.0"
