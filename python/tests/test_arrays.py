"""Meshes and landmarks through numpy: round trips, and the errors of bad arrays and files
(ValueError / OSError with the library's messages, the same the CLI prints)."""
import numpy as np
import pytest

import bodyshape


def tetrahedron():
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]) * 0.3
    V += np.random.default_rng(3).normal(scale=1e-3, size=V.shape)  # not exactly representable
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int32)
    return V, F


@pytest.mark.parametrize("ext", [".ply", ".obj", ".PLY"])
def test_mesh_round_trip_is_exact(tmp_path, ext):
    V, F = tetrahedron()
    path = tmp_path / ("t" + ext)
    bodyshape.write_mesh(path, V, F)
    V2, F2 = bodyshape.read_mesh(str(path))
    assert V2.dtype == np.float64 and V2.shape == V.shape
    assert F2.dtype == np.int32 and F2.shape == F.shape
    assert np.array_equal(V2, V)  # bit-exact doubles
    assert np.array_equal(F2, F)


def test_other_dtypes_and_layouts_are_converted(tmp_path):
    V, F = tetrahedron()
    path = tmp_path / "t.ply"
    # Fortran order, float32 vertices, int64 faces, and a list of lists.
    bodyshape.write_mesh(path, np.asfortranarray(V.astype(np.float32)), F.astype(np.int64).tolist())
    V2, F2 = bodyshape.read_mesh(path)
    assert np.array_equal(V2, V.astype(np.float32).astype(np.float64))
    assert np.array_equal(F2, F)


def test_read_mesh_scale(tmp_path):
    V, F = tetrahedron()
    bodyshape.write_mesh(tmp_path / "t.obj", V, F)
    V2, _ = bodyshape.read_mesh(tmp_path / "t.obj", scale=0.1)
    assert np.allclose(V2, V * 0.1, rtol=1e-15, atol=0)


def test_landmark_file_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    sets = [{n: rng.normal(size=3) for n in bodyshape.LANDMARK_NAMES} for _ in range(2)]
    bodyshape.write_landmarks(tmp_path / "l.json", sets)
    back = bodyshape.read_landmarks(tmp_path / "l.json")
    assert len(back) == 2
    for a, b in zip(sets, back):
        assert list(b) == list(bodyshape.LANDMARK_NAMES)
        for n in bodyshape.LANDMARK_NAMES:
            assert np.array_equal(a[n], b[n])
    # A (14, 3) array is one set in LANDMARK_NAMES order.
    P = np.stack([sets[0][n] for n in bodyshape.LANDMARK_NAMES])
    bodyshape.write_landmarks(tmp_path / "one.json", P)
    (one,) = bodyshape.read_landmarks(tmp_path / "one.json")
    assert np.array_equal(np.stack([one[n] for n in bodyshape.LANDMARK_NAMES]), P)


@pytest.mark.parametrize("V, F, argument", [
    (np.zeros((4, 2)), np.zeros((1, 3), np.int32), "V"),
    (np.zeros(12), np.zeros((1, 3), np.int32), "V"),
    (np.array([["a", "b", "c"]]), np.zeros((1, 3), np.int32), "V"),
    (np.full((4, 3), np.nan), np.zeros((1, 3), np.int32), "V"),
    (np.zeros((4, 3)), np.array([[0, 1, 4]]), "F"),
    (np.zeros((4, 3)), np.array([[0, 1, -1]]), "F"),
    (np.zeros((4, 3)), np.array([[0.0, 1.0, 2.0]]), "F"),
    (np.zeros((4, 3)), np.zeros((2, 4), np.int32), "F"),
])
def test_bad_arrays_are_value_errors_naming_the_argument(tmp_path, V, F, argument):
    with pytest.raises(ValueError) as e:
        bodyshape.write_mesh(tmp_path / "x.ply", V, F)
    assert str(e.value).startswith(argument + ":")
    assert not (tmp_path / "x.ply").exists()


def test_bad_landmarks_are_value_errors(tmp_path):
    lm = {n: np.zeros(3) for n in bodyshape.LANDMARK_NAMES}
    del lm["navel"]
    with pytest.raises(ValueError, match="landmark 'navel' is missing"):
        bodyshape.write_landmarks(tmp_path / "l.json", lm)
    lm["navel"] = np.zeros(3)
    lm["nose"] = np.zeros(3)
    with pytest.raises(ValueError, match="unknown landmark 'nose'"):
        bodyshape.write_landmarks(tmp_path / "l.json", lm)
    with pytest.raises(ValueError, match=r"\(14, 3\)"):
        bodyshape.write_landmarks(tmp_path / "l.json", np.zeros((13, 3)))


def cli_error(cli, *args):
    r = cli(*args, check=False)
    assert r.returncode != 0
    return r.stdout + r.stderr


def test_file_errors_are_os_errors_with_the_cli_messages(tmp_path, cli):
    # Missing, truncated and wrongly named mesh files: the CLI prints the same message.
    V, F = tetrahedron()
    bodyshape.write_mesh(tmp_path / "t.ply", V, F)
    data = (tmp_path / "t.ply").read_bytes()
    (tmp_path / "cut.ply").write_bytes(data[: len(data) - 20])
    (tmp_path / "t.stl").write_bytes(b"solid x\n")
    bad_obj = tmp_path / "bad.obj"
    bad_obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    for name in ["missing.ply", "cut.ply", "t.stl", "bad.obj"]:
        path = tmp_path / name
        with pytest.raises(OSError) as e:
            bodyshape.read_mesh(path)
        message = str(e.value)
        assert str(path) in message
        assert message in cli_error(cli, "mesh", "info", path)


def test_model_file_errors_are_os_errors_with_the_cli_messages(tmp_path, cli):
    (tmp_path / "junk.npz").write_bytes(b"this is not a zip file")
    for name in ["junk.npz", "missing.npz"]:
        path = tmp_path / name
        with pytest.raises(OSError) as e:
            bodyshape.Model.load(path)
        assert str(path) in str(e.value)
        if name != "missing.npz":  # the CLI checks that its --model exists before reading
            assert str(e.value) in cli_error(cli, "inspect", path)


def test_landmark_file_errors_are_os_errors(tmp_path):
    (tmp_path / "l.json").write_text('{"format": "bodyshape-landmarks", "version": 1}')
    with pytest.raises(OSError) as e:
        bodyshape.read_landmarks(tmp_path / "l.json")
    assert str(tmp_path / "l.json") in str(e.value)


def test_docstrings_name_shapes_and_units():
    for f in [bodyshape.read_mesh, bodyshape.write_mesh, bodyshape.fit, bodyshape.measure,
              bodyshape.synth_scan, bodyshape.synth_sequence, bodyshape.train,
              bodyshape.synth_database, bodyshape.Model.load, bodyshape.read_landmarks]:
        assert f.__doc__ and len(f.__doc__) > 80, f
    assert "(n, 3) float64" in bodyshape.read_mesh.__doc__
    assert "metres" in bodyshape.fit.__doc__
    assert "(n, 3) float64" in bodyshape.Model.template.__doc__
    assert "int32" in bodyshape.Model.faces.__doc__
