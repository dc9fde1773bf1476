"""fuzzyride: fuzzy active-suspension control as FMUs (D'Amato & Viassolo, 2000).

Three floors, imports pointing down: ``fuzzyride.cosim`` (runs FMUs) uses
``fuzzyride.synthesis`` (pure math) and ``fuzzyride.fmus`` (what runs inside the FMUs).
"""

__version__ = "0.1.0"
