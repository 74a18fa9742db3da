"""The exact projection's one-pass kernel (``exact_fused``, no minimum support) equals the
two-pass kernels it replaces on that path (``exact_separable`` / ``exact_rays`` with
``min_n = 0``: keys into a row buffer, then the column minima) bit for bit: keys, winning
pixels and free distances, on random cameras (with and without lens distortion), mounts,
configs and frames with holes, NaN, +-Inf and negatives."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from depthnav import DepthToScan, ScanConfig
from depthnav.perception import _scan_kernels as K
from tests._helpers.strategies import cameras, mounts


def _run(conv: DepthToScan, depth: np.ndarray, track: bool, want_free: bool, fused: bool):
    t = conv.tables
    s = np.float32(1.0 if depth.dtype.kind == "f" else 0.001)
    h = conv.mount.height_m
    lo = np.float32((t.height_lo_m - h) / np.float64(s))
    hi = np.float32((t.height_hi_m - h) / np.float64(s))
    rmin2 = np.float32((conv.config.range_min_m / np.float64(s)) ** 2)
    rmax2 = np.float32((conv.config.range_max_m / np.float64(s)) ** 2)
    w = conv.camera.width
    keys = np.full(t.n_bins + 1, K.KEY_NONE, np.float32)  # + the run ends' guard bin
    win = np.full(t.n_bins + 1 if track else 0, -1, np.int32)
    free = np.zeros(t.n_bins + 3 if want_free else 0, np.float32)
    acc, accrow = np.empty(w, np.float32), np.zeros(w, np.int32)
    fs = np.empty((2, w), np.float32)
    far = np.float32(K.FAR_DEPTH_M / np.float64(s))
    fl = depth.dtype.kind == "f"
    g = (t.flush_ptr, t.flush_pair, t.reset_ptr, t.reset_col)
    own = (t.own_ptr, t.own_pair, t.own_reset_ptr, t.own_reset_col)
    sep = t.rays is None
    a = t.ray_a if sep else np.empty((3, 0), np.float32)
    b = t.ray_b if sep else np.empty((3, 0), np.float32)
    if fused:
        K.exact_fused(depth, t.rows, lo, hi, a[0], a[1], a[2], b[0], b[1], b[2],
                      np.empty((0, 0, 3), np.float32) if sep else t.rays, t.run_ptr,
                      t.run_end, rmin2, rmax2, keys, acc, accrow, win, fl, want_free, far,
                      t.own_run_ptr, t.own_run_end, free, fs[1])
    elif sep:
        K.exact_separable(depth, t.rows, s, lo, hi, a[0], a[1], a[2], b[0], b[1], b[2], *g,
                          rmin2, rmax2, keys, np.empty(w + 1, np.float32), acc, accrow, win,
                          np.int64(0), np.float32(0.05), fl, want_free, far, *own, free,
                          fs[0], fs[1])
    else:
        K.exact_rays(depth, t.rows, s, lo, hi, t.rays, *g, rmin2, rmax2, keys,
                     np.empty(w + 1, np.float32), acc, accrow, win, np.int64(0),
                     np.float32(0.05), fl, want_free, far, *own, free, fs[0], fs[1])
    n = t.n_bins
    keys, win, free = keys[:n], win[:n], free[1:n + 1]  # the guard slots are scratch
    if track:
        win[keys >= K.KEY_NONE] = -1  # no winner: the slot is scratch
    return keys.view(np.uint32), win, free.view(np.uint32)


@settings(max_examples=40, deadline=None)
@given(cameras(), mounts, st.floats(0.2, 2.0), st.booleans(),
       st.sampled_from(["uint16", "float32"]), st.data())
def test_fused_kernel_equals_the_two_pass_kernels(camera, mount, band_top_m, ground_remove,
                                                  dtype, data):
    cfg = ScanConfig(projection="exact", ground_remove=ground_remove,
                     obstacle_height_max_m=band_top_m, range_max_m=6.0, min_neighbors=0)
    conv = DepthToScan(camera, cfg, mount, kernels="compiled")
    shape = (camera.height, camera.width)
    if dtype == "uint16":
        depth = data.draw(hnp.arrays(np.uint16, shape, elements=st.integers(0, 9000)))
    else:
        depth = data.draw(hnp.arrays(np.float32, shape, elements=st.one_of(
            st.floats(-1.0, 9.0, width=32), st.sampled_from([np.nan, np.inf, -np.inf, 0.0]))))
    for track in (False, True):
        for want_free in (False, True):
            old = _run(conv, depth, track, want_free, fused=False)
            new = _run(conv, depth, track, want_free, fused=True)
            for o, n in zip(old, new, strict=True):
                np.testing.assert_array_equal(n, o)


@st.composite
def _bin_spans(draw):
    """Per-pixel bin spans (R, W) as a tilted camera's: each column's first bin drifts with
    the row; spans of 0 (unused: b0 > b1) to 4 bins."""
    n_rows, width = draw(st.integers(1, 12)), draw(st.integers(1, 9))
    start = draw(hnp.arrays(np.int64, (width,), elements=st.integers(0, 20)))
    drift = draw(hnp.arrays(np.int64, (n_rows, width), elements=st.integers(0, 1)))
    b0 = start[None, :] + np.cumsum(drift, axis=0)
    extra = draw(hnp.arrays(np.int64, (n_rows, width), elements=st.integers(-1, 3)))
    b1 = b0 + extra
    return b0.astype(np.int32), np.where(extra < 0, b0 - 1, b1).astype(np.int32)


@settings(max_examples=200, deadline=None)
@given(_bin_spans())
def test_run_ends_hand_over_what_the_flush_pairs_do(spans):
    """The one-pass kernel's run ends (one entry per run of up to two bins, a ``keep`` bit
    on the first entries of longer runs, a guard bin for runs without bins) unpack to the
    two-pass kernels' flush pairs and restarts, in the same order."""
    from depthnav.perception import _scan_numpy as N
    from depthnav.perception.scan import _flush_tables, _run_tables

    b0, b1 = spans
    guard = int(max(b0.max(), b1.max())) + 1
    runs = _run_tables(b0, b1, guard)
    assert runs["run_ptr"] is not None and runs["run_end"] is not None
    flush = _flush_tables(b0, b1)
    got = N._flush_lists(runs["run_ptr"], runs["run_end"], b0.shape[0], guard, True)
    for g, key in zip(got, ("flush_ptr", "flush_pair", "reset_ptr", "reset_col"), strict=True):
        np.testing.assert_array_equal(g, flush[key])
    # at most two bins per entry, and one entry per run of one or two bins
    n_runs = int(flush["reset_ptr"][-1]) + b0.shape[1]  # the restarts + the final ends
    spans_left = np.diff(runs["run_ptr"]).sum()
    assert spans_left >= n_runs
    assert spans_left <= n_runs + (np.maximum(b1 - b0 + 1, 0) > 2).sum()
