"""The MLP's compiled single-sample kernel (exo_pin.networks.mlp_kernel): the packed buffer's layout,
the forward pass against numpy, and the hybrid tick fused to it."""

from __future__ import annotations

import numpy as np

from exo_pin.features import LEG
from exo_pin.networks.mlp_kernel import FusedMLP, pack


def layers(rng, sizes=(23, 9, 5, 7)):
    W = [rng.normal(0, 0.5, (n_out, n_in)) for n_in, n_out in zip(sizes, sizes[1:])]
    b = [rng.normal(0, 0.5, n_out) for n_out in sizes[1:]]
    return W, b


def numpy_forward(W, b, x):
    h = x
    for w, bb in zip(W[:-1], b[:-1]):
        h = np.tanh(w @ h + bb)
    return W[-1] @ h + b[-1]


def test_pack_lays_out_each_layer_row_major_then_its_bias():
    W = [np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]), np.array([[7.0, 8.0, 9.0]])]
    b = [np.array([-1.0, -2.0, -3.0]), np.array([-4.0])]
    flat, shapes = pack(W, b)
    np.testing.assert_array_equal(flat, [1, 2, 3, 4, 5, 6, -1, -2, -3, 7, 8, 9, -4])
    assert flat.dtype == np.float64 and shapes.dtype == np.int64
    np.testing.assert_array_equal(shapes, [[3, 2], [1, 3]])


def test_the_kernel_is_the_tanh_mlp(rng):
    W, b = layers(rng)
    f = FusedMLP(W, b)
    assert f.n_inputs == 23 and f.work.shape == (2, 9)
    for _ in range(5):
        x = rng.normal(size=23)
        np.testing.assert_allclose(f(x), numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
    out = np.empty(7)
    assert f(x, out) is out and f(x) is f.out  # no allocation: the caller's buffer, or its own
    # one layer is linear: no tanh anywhere
    lin = FusedMLP([np.eye(2) * 3.0], [np.array([1.0, -1.0])])
    np.testing.assert_array_equal(lin(np.array([2.0, 5.0])), [7.0, 14.0])


def test_the_fused_hybrid_tick_is_the_network_plus_pd(rng):
    W, b = layers(rng)
    f = FusedMLP(W, b, LEG.offsets)
    q_d, qd_d, qdd_d = rng.normal(size=(3, 7))
    subject = np.array([1.78, 77.0])
    q, v = q_d + 0.01, qd_d - 0.02
    kp, kv = np.full(7, 3000.0), np.full(7, 250.0)
    x, ff, fb, tau = np.empty(23), np.empty(7), np.empty(7), np.empty(7)
    f.hybrid(q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, ff, fb, tau)
    np.testing.assert_array_equal(x, np.concatenate([q_d, qd_d, qdd_d, subject]))
    np.testing.assert_allclose(ff, numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fb, -3000.0 * 0.01 + 250.0 * 0.02, rtol=1e-9)
    np.testing.assert_array_equal(tau, ff + fb)


def test_the_tick_places_each_block_at_its_offset(rng):
    """The kernel does not know the layout: the offsets alone place the blocks (here reversed: subject first)."""
    W, b = layers(rng, (23, 7))
    f = FusedMLP(W, b, np.array([16, 9, 2, 0]))
    blocks = rng.normal(size=(3, 7))
    x, ff, fb, tau = np.empty(23), np.empty(7), np.empty(7), np.empty(7)
    z = np.zeros(7)
    f.hybrid(*blocks, np.array([1.5, 60.0]), z, z, z, z, x, ff, fb, tau)
    np.testing.assert_array_equal(x[:2], [1.5, 60.0])
    np.testing.assert_array_equal(x[16:], blocks[0])
    np.testing.assert_array_equal(x[9:16], blocks[1])
    np.testing.assert_array_equal(x[2:9], blocks[2])
    np.testing.assert_array_equal(fb, 0.0)
    np.testing.assert_allclose(ff, numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
