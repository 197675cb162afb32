"""The mesh road's grid search (compiled and numpy) against a plain search over every face.

The grid only narrows which faces are tested; the answer must be what testing every face
with the same barycentric formula gives: the highest face containing the point, among
equal heights the larger face index. Checked bit for bit on a rough 1 cm ground with a
raised block (steep edges, two faces over its points), a ramp through the ground (now
above, now below it), two coplanar decks (exact ties) and a duplicated face, at random
points, at every vertex and at the midpoint of every edge (exactly on the edge two faces
share), plus NaN and infinite points.
"""

import numpy as np
import pytest

from tireroad.roads.mesh import BARY_EPS, MeshRoad, grid_query_kernel


def rough_ground(n=41, seed=11):
    """[0, 2] x [-1, 1] m at 5 cm, jittered x-y inside, heights N(0, 1 cm)."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.linspace(0, 2, n), np.linspace(-1, 1, n), indexing="ij")
    jitter = rng.uniform(-0.3, 0.3, (2, n, n)) * 0.05
    jitter[:, [0, -1], :] = 0
    jitter[:, :, [0, -1]] = 0
    V = np.column_stack([(gx + jitter[0]).ravel(), (gy + jitter[1]).ravel(), rng.normal(0, 0.01, n * n)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                        np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
    return V, F


def quad(x0, x1, y0, y1, z00, z10, z11, z01, flip=False):
    """Four corners and two triangles of a quad (``flip``: the other diagonal)."""
    V = [[x0, y0, z00], [x1, y0, z10], [x1, y1, z11], [x0, y1, z01]]
    F = [[0, 1, 3], [1, 2, 3]] if flip else [[0, 1, 2], [0, 2, 3]]
    return V, F


def layered_mesh():
    """Ground, a 5 cm block with a vertical wall, a ramp through the ground, a coplanar deck on
    the block top and a duplicate of the block's first top face (faces in that order); every
    face its own mu, so that mu names the face found."""
    bx0, bx1, by0, by1 = 0.813, 1.187, -0.291, 0.307
    block = quad(bx0, bx1, by0, by1, 0.05, 0.05, 0.05, 0.05)
    pieces = [rough_ground(), block,
              ([[bx0, by0, 0.05], [bx1, by0, 0.05], [bx1, by0, -0.02], [bx0, by0, -0.02]],
               [[0, 1, 2], [0, 2, 3]]),                                     # vertical wall: never walked on
              quad(0.213, 1.791, 0.41, 0.597, -0.02, 0.06, 0.06, -0.02),    # ramp through the ground
              quad(0.9, 1.1, -0.1, 0.1, 0.05, 0.05, 0.05, 0.05, flip=True), # coplanar deck: exact ties
              (block[0][:3], [block[1][0]])]                                # the same triangle again
    V, F, count = [], [], 0
    for v, f in pieces:
        V.append(np.asarray(v, float))
        F.append(np.asarray(f) + count)
        count += len(v)
    V, F = np.concatenate(V), np.concatenate(F)
    return V, F, 0.5 + 0.5 * np.arange(len(F)) / len(F)


def probe_points(road, rng):
    """Random points over and beyond the mesh, every vertex, every edge's midpoint, NaN/inf."""
    V, F = road.vertices, road.faces
    x0, x1, y0, y1 = road.bounds
    rand = np.column_stack([rng.uniform(x0 - 0.1, x1 + 0.1, 20000), rng.uniform(y0 - 0.1, y1 + 0.1, 20000)])
    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    mid = 0.5 * (V[edges[:, 0], :2] + V[edges[:, 1], :2])
    bad = np.array([[np.nan, 0.0], [0.5, np.nan], [np.inf, 0.0], [1.0, -np.inf], [np.nan, np.nan]])
    p = np.concatenate([rand, V[:, :2], mid, bad])
    return np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])


def per_face_search(road, x, y):
    """Every walkable face tested: (index into table.ids or -1, z, number of faces containing
    the point, whether the top height is shared by two or more of them)."""
    c = road.table.coef
    with np.errstate(invalid="ignore"):                  # NaN and infinite points: inside nothing
        dx, dy = x[:, None] - c[:, 0], y[:, None] - c[:, 1]
        u = dx * c[:, 2] + dy * c[:, 3]
        v = dx * c[:, 4] + dy * c[:, 5]
        inside = (u >= -BARY_EPS) & (v >= -BARY_EPS) & (u + v <= 1.0 + BARY_EPS)
        z = np.where(inside, c[:, 6] + u * c[:, 7] + v * c[:, 8], -np.inf)
    top = inside & (z == z.max(axis=1, keepdims=True))
    last = len(c) - 1 - np.argmax(top[:, ::-1], axis=1)                     # the larger index wins ties
    found = inside.any(axis=1)
    k = np.where(found, last, -1)
    return k, np.where(found, z[np.arange(len(x)), np.maximum(k, 0)], np.nan), inside.sum(1), top.sum(1) > 1


def bits(a):
    return np.ascontiguousarray(a).view(np.uint8)


@pytest.fixture(scope="module")
def case():
    road = MeshRoad(*layered_mesh())
    x, y = probe_points(road, np.random.default_rng(2))
    return road, x, y, per_face_search(road, x, y)


def test_the_probe_covers_layers_ties_edges_and_misses(case):
    road, x, y, (k, z, n_inside, tie) = case
    assert (n_inside >= 2).sum() > 2000                 # shared edges, block, ramp, deck
    assert tie.sum() > 500                              # coplanar faces, shared edges of flat faces
    face = road.table.ids[k[k >= 0]]
    assert {len(road.faces) - 1, len(road.faces) - 3} <= set(face)   # the duplicate and the deck win ties
    assert (k < 0).sum() > 500 and not np.isfinite(z[-5:]).any()
    on_block = (k >= 0) & (np.abs(z - 0.05) < 1e-15)
    assert on_block.sum() > 1000                        # the block's top, over the ground
    # the ramp is above the ground at its high end, under it at its low end
    ramp = np.isin(road.table.ids[np.maximum(k, 0)], len(road.faces) - 1 - np.arange(3, 5)) & (k >= 0)
    assert ramp.sum() > 200 and ((y > 0.42) & (y < 0.59) & (x < 0.3) & ~ramp & (k >= 0)).sum() > 10


def test_compiled_grid_search_is_the_per_face_search_to_the_bit(case):
    road, x, y, (k, z, _, _) = case
    b = road.backend
    got = grid_query_kernel(x, y, b.origin, b.h, b.shape, b.cell_start, b.cell_faces, road.table.coef,
                            road.face_normal, road.walk_mu)
    hit = k >= 0
    normal = np.where(hit[:, None], road.face_normal[np.maximum(k, 0)], [0.0, 0.0, 1.0])
    mu = np.where(hit, road.walk_mu[np.maximum(k, 0)], 0.0)
    for a, want in zip(got, (z, normal, mu, hit)):
        assert a.dtype == want.dtype and a.shape == want.shape
        np.testing.assert_array_equal(bits(a), bits(want))
    q = road.query(x, y)                                  # the road's own query (compiled where numba is)
    for a, want in zip((q.z, q.normal, q.mu, q.inside), got):
        np.testing.assert_array_equal(bits(a), bits(want))


def test_numpy_grid_search_picks_the_same_faces(case):
    road, x, y, (k, _, _, _) = case
    np.testing.assert_array_equal(road.backend.top_face(x, y), k)


def test_the_chosen_face_holds_the_point_at_its_plane_height(case):
    road, x, y, (k, z, _, _) = case
    hit = k >= 0
    p0, p1, p2 = (road.vertices[road.faces[road.table.ids[k[hit]], i]] for i in range(3))
    n = np.cross(p1 - p0, p2 - p0)
    plane_z = p0[:, 2] - (n[:, 0] * (x[hit] - p0[:, 0]) + n[:, 1] * (y[hit] - p0[:, 1])) / n[:, 2]
    np.testing.assert_allclose(z[hit], plane_z, atol=1e-12)
    assert (z[hit] >= -0.05).all() and (z[hit] <= 0.0601).all()
