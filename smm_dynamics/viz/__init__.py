"""Visualisation: matplotlib figures of scenario results (meshcat scenes live in sibling modules).

Heavy dependencies are imported where they are used: ``plots_cmg`` imports matplotlib (Agg
backend) only when a figure is drawn.
"""

__all__: list[str] = []
