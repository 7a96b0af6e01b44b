"""The run metrics against closed forms."""

import numpy as np
import pytest

from swarm.metrics import settled_error

pytestmark = pytest.mark.timeout(10)

TARGETS = np.array([[0.0, 0.0], [10.0, 0.0]])


def hold(offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ten seconds at 20 Hz of the two agents at TARGETS + offsets[k % len(offsets)]."""
    t = np.arange(201) / 20.0
    x = TARGETS[None] + offsets[np.arange(t.size) % len(offsets)]
    return t, x


def test_zero_mean_jitter_settles_at_the_target_and_an_offset_is_kept():
    a = 0.4
    jitter = np.array([[[a, 0.0], [0.0, -a]], [[-a, 0.0], [0.0, a]]])  # +-a about each target, period 2 ticks
    t, x = hold(jitter)
    assert np.linalg.norm(x[-1] - TARGETS, axis=-1).max() == pytest.approx(a)
    assert settled_error(t, x, TARGETS) < 0.01 * a  # 101 samples in the window: one unpaired
    t, x = hold(np.array([[[0.0, 0.0], [0.3, 0.4]]]))
    assert settled_error(t, x, TARGETS) == pytest.approx(0.5)


def test_only_the_last_window_counts_and_a_short_run_is_averaged_whole():
    t = np.arange(201) / 20.0
    x = np.repeat(TARGETS[None], t.size, axis=0)
    x[t < 4.9, 0, 0] = 100.0  # far off before the last 5 s
    assert settled_error(t, x, TARGETS) == 0.0
    assert settled_error(t, x, TARGETS, window=6.0) == pytest.approx(100.0 * 18 / 121)  # t = 4.0-4.85 s of 4.0-10.0 s
    short = t <= 2.0
    assert settled_error(t[short], x[short], TARGETS) == pytest.approx(100.0)
