"""Keep the objects a node builds at start-up out of Python's garbage collections.

A node imports numpy, zenoh, piqp, pymavlink and pydantic and assembles its scenario: some 10^5
tracked objects that live until it exits. Every full collection walks them all again, and the
control loop allocates enough to trigger one every few seconds - a pause of milliseconds in a
20 ms period. After start-up they go into the permanent generation once; collections then only
walk what the loop itself made.
"""

from __future__ import annotations

import gc


def freeze_startup_objects() -> None:
    """Collect once, then exempt every object alive now from later collections (call when set up)."""
    gc.collect()
    gc.freeze()
