"""Demonstrations and the baseline learned from them (docs/specification.md §5.9).

* :mod:`spacerl.demos.format` — the on-disk format (chunked ``.npz`` and a JSON manifest);
* :mod:`spacerl.demos.recorder` — a person drives with the arrow keys (pygame);
* :mod:`spacerl.demos.scripted` — a scripted driver from the true car state;
* :mod:`spacerl.demos.offline` — DDPG (the paper's) or behaviour cloning → a baseline π_B.
"""

from spacerl.demos.format import DEMO_FORMAT, Demos, DemoWriter, load_demos

__all__ = ["DEMO_FORMAT", "DemoWriter", "Demos", "load_demos"]
