"""The MLP's compiled single-sample kernel (exo_pin.networks.mlp_kernel): the packed buffer's layout,
the forward pass against numpy, and the hybrid tick fused to it."""

from __future__ import annotations

import numpy as np

from exo_pin.features import LEG
from exo_pin.networks.mlp_kernel import FusedMLP, mlp_forward, pack, pack_transposed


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
    assert f.n_inputs == 23 and f.work.shape == (3, 9)
    for _ in range(5):
        x = rng.normal(size=23)
        np.testing.assert_allclose(f(x), numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
    out = np.empty(7)
    assert f(x, out) is out and f(x) is f.out  # no allocation: the caller's buffer, or its own
    # one layer is linear: no tanh anywhere
    lin = FusedMLP([np.eye(2) * 3.0], [np.array([1.0, -1.0])])
    np.testing.assert_array_equal(lin(np.array([2.0, 5.0])), [7.0, 14.0])


def test_pack_transposed_lays_out_each_layer_column_major_then_its_bias():
    W = [np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]), np.array([[7.0, 8.0, 9.0]])]
    b = [np.array([-1.0, -2.0, -3.0]), np.array([-4.0])]
    np.testing.assert_array_equal(pack_transposed(W, b), [1, 3, 5, 2, 4, 6, -1, -2, -3, 7, 8, 9, -4])


def test_the_transposed_kernel_gives_the_row_major_kernels_bits(rng):
    """FusedMLP runs the transposed layout (its loops vectorise); each output is summed in the same
    order as mlp_forward's, so the two agree to the bit, on the paper's sizes and a wide network."""
    for sizes in ((23, 21, 14, 7, 7), (23, 128, 128, 7), (5, 3)):
        W, b = layers(rng, sizes)
        f = FusedMLP(W, b)
        flat, shapes = pack(W, b)
        work = np.zeros((2, max(sizes[1:])))
        for _ in range(20):
            x = rng.normal(size=sizes[0]) * 2.0
            np.testing.assert_array_equal(f(x), mlp_forward(flat, shapes, x, work, np.empty(sizes[-1])))


def bound_tick(f, subject, kp, kv):
    tick, out = f.bind(subject, kp, kv)
    return tick, out


def test_the_fused_hybrid_tick_is_the_network_plus_pd(rng):
    W, b = layers(rng)
    f = FusedMLP(W, b, LEG.offsets)
    q_d, qd_d, qdd_d = rng.normal(size=(3, 7))
    subject = np.array([1.78, 77.0])
    q, v = q_d + 0.01, qd_d - 0.02
    kp, kv = np.full(7, 3000.0), np.full(7, 250.0)
    tick, (ff, fb, tau) = bound_tick(f, subject, kp, kv)
    kp[:] = 0.0  # the gains were copied
    assert tick(q_d, qd_d, qdd_d, q, v) is True
    x = np.concatenate([q_d, qd_d, qdd_d, subject])
    np.testing.assert_allclose(ff, numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fb, -3000.0 * 0.01 + 250.0 * 0.02, rtol=1e-9)
    np.testing.assert_array_equal(tau, ff + fb)
    # vectors it does not read as they are: nothing computed, False (the controller converts them)
    before = tau.copy()
    strided = np.stack([q, q], axis=1)[:, 0]
    assert tick(q_d, qd_d, qdd_d, strided, v) is False
    assert tick(q_d, qd_d, qdd_d, q, v[:6]) is False
    np.testing.assert_array_equal(tau, before)
    # two bindings do not share their buffers
    other, (ff2, _, _) = bound_tick(f, np.array([1.5, 60.0]), kp, kv)
    assert other(q_d, qd_d, qdd_d, q, v) is True
    assert not np.array_equal(ff2, ff)
    np.testing.assert_array_equal(tau, before)


def test_the_tick_places_each_block_at_its_offset(rng):
    """The kernel does not know the layout: the offsets alone place the blocks (here reversed: subject first)."""
    W, b = layers(rng, (23, 7))
    f = FusedMLP(W, b, np.array([16, 9, 2, 0]))
    blocks = rng.normal(size=(3, 7))
    z = np.zeros(7)
    tick, (ff, fb, tau) = bound_tick(f, np.array([1.5, 60.0]), z, z)
    assert tick(*blocks, z, z) is True
    x = np.concatenate([[1.5, 60.0], blocks[2], blocks[1], blocks[0]])
    np.testing.assert_array_equal(fb, 0.0)
    np.testing.assert_allclose(ff, numpy_forward(W, b, x), rtol=1e-12, atol=1e-12)
