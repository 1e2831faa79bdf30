"""Training, generating and fitting from Python against the CLI on the same input: a small
proxy-topology model (6 subjects x 2 postures) and one dressed scan at 1 cm, made once per
pytest run; the fit's measurements and bodies must be those `bodyshape fit` writes."""
import json
import threading

import numpy as np
import pytest

import bodyshape

RESOLUTION = "proxy:female1605"
CLOTHES = ["female_sportsuit01", "shoes03"]


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fit")


@pytest.fixture(scope="session")
def model_file(work):
    db = bodyshape.synth_database(work / "db", subjects=6, postures=2, seed=5,
                                  resolution=RESOLUTION)
    assert db["meshes"] == 12
    model = bodyshape.train(work / "db", canonical_landmarks=100)
    model.save(work / "model.npz")
    return work / "model.npz"


@pytest.fixture(scope="session")
def model(model_file):
    return bodyshape.Model.load(model_file)


@pytest.fixture(scope="session")
def scan_set(work):
    return bodyshape.synth_scan(1, seed=7, resolution=RESOLUTION, voxel=0.01, clothes=CLOTHES,
                                out=work / "scan")


@pytest.fixture(scope="session")
def python_fit(model, scan_set):
    return bodyshape.fit(model, scan_set.scans, scan_set.landmarks, mode="postures")


@pytest.fixture(scope="session")
def cli_fit(cli, work, model_file, scan_set):
    out = work / "cli-fit"
    cli("-q", "fit", "--model", model_file, "--landmarks", work / "scan/truth/landmarks.json",
        "--mode", "postures", "--out", out, *scan_set.scan_files)
    return out


def test_model_arrays(model, model_file, cli):
    n = model.num_vertices
    assert model.template.shape == (n, 3) and model.template.dtype == np.float64
    assert model.faces.dtype == np.int32 and model.faces.max() == n - 1
    assert model.landmark_vertices.shape == (14,)
    assert model.joints.shape == (18, 3)
    c = model.shape_variances.shape[0]
    assert model.shape_components.shape == (3 * n + 1, c)
    assert np.allclose(model.shape_components.T @ model.shape_components, np.eye(c), atol=1e-9)
    assert np.allclose(model.skinning_weights.sum(axis=1), 1)
    # What `bodyshape inspect --json` says of the same file.
    info = json.loads(cli("inspect", "--json", model_file).stdout)
    assert info == model.info()


def test_model_save_load_round_trip(model, work):
    model.save(work / "again.npz")
    again = bodyshape.Model.load(work / "again.npz")
    for name in ["template", "faces", "landmark_vertices", "joints", "shape_components",
                 "shape_mean", "shape_variances", "skinning_weights"]:
        assert np.array_equal(getattr(again, name), getattr(model, name)), name


def test_synth_scan_matches_the_files_and_the_cli(scan_set, work, cli):
    assert len(scan_set.scans) == 1 and len(scan_set.landmarks) == 1
    V, F = scan_set.scans[0]
    assert V.dtype == np.float64 and V.shape[1] == 3 and F.dtype == np.int32
    (lm,) = bodyshape.read_landmarks(work / "scan/truth/landmarks.json")
    for n in bodyshape.LANDMARK_NAMES:
        assert np.array_equal(lm[n], scan_set.landmarks[0][n])
    truth = json.loads((work / "scan/truth/measurements.json").read_text())
    assert scan_set.measurements == {k: truth[k] for k in scan_set.measurements}
    # The CLI generates the same scan from the same seed and options.
    cli("-q", "synth", "scan", "--out", work / "cli-scan", "--postures", 1, "--seed", 7,
        "--resolution", RESOLUTION, "--voxel", 0.01, "--clothes", ",".join(CLOTHES))
    V2, F2 = bodyshape.read_mesh(work / "cli-scan/scans/000.ply")
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    Vb, Fb = scan_set.truth_bodies[0]
    assert Vb.shape == (1605, 3)


def test_decimated_scans_match_the_cli(work, cli):
    seq = bodyshape.synth_sequence("walk", 2, max_frames=1, seed=3, resolution=RESOLUTION,
                                   voxel=0.01, decimate=3000, out=work / "walk-3k")
    V, F = seq.scans[0]
    assert 2900 <= len(V) <= 3000
    cli("-q", "synth", "sequence", "--out", work / "cli-walk-3k", "--motion", "walk", "--frames",
        2, "--seed", 3, "--resolution", RESOLUTION, "--voxel", 0.01, "--decimate", 3000)
    V2, F2 = bodyshape.read_mesh(work / "cli-walk-3k/scans/000.ply")
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    with pytest.raises(ValueError, match="decimate: expected 0 or a vertex count"):
        bodyshape.synth_scan(1, decimate=50)


def test_fit_matches_the_cli(python_fit, cli_fit, model):
    result = json.loads((cli_fit / "result.json").read_text())
    for k, v in python_fit.measurements.items():
        assert python_fit.measurements[k] == pytest.approx(result["measurements"][k], abs=1e-9), k
    V, F = bodyshape.read_mesh(cli_fit / "body_standard.ply")
    assert np.array_equal(F, python_fit.faces) and np.array_equal(F, model.faces)
    assert np.allclose(V, python_fit.body_standard, rtol=0, atol=1e-9)
    (frame,) = python_fit.frames
    assert frame.ok and result["frames"][0]["status"] == "ok"
    assert np.allclose(frame.posture["vector"],
                       bodyshape_vector(result["frames"][0]["posture"]), atol=1e-9)
    Vf, _ = bodyshape.read_mesh(cli_fit / "frames/000.ply")
    assert np.allclose(Vf, python_fit.bodies[0], rtol=0, atol=1e-9)
    assert result["quality"]["flags"] == python_fit.quality["flags"]


def bodyshape_vector(posture_json):
    """The flat 55-vector of a result.json posture."""
    return np.asarray(posture_json["vector"], dtype=np.float64)


def test_sequence_fit_matches_the_cli(model, model_file, work, cli):
    seq = bodyshape.synth_sequence("squat", 31, max_frames=2, seed=9, resolution=RESOLUTION,
                                   voxel=0.01, out=work / "squat")
    assert len(seq.scans) == len(seq.truth_bodies) == len(seq.landmarks) == 2
    # Landmarks of the first frame only: the second frame's are predicted (step 1).
    mine = bodyshape.fit(model, seq.scans, seq.landmarks[0], mode="sequence")
    assert [f.landmarks_given for f in mine.frames] == [True, False]
    bodyshape.write_landmarks(work / "squat-first.json", seq.landmarks[0])
    cli("-q", "fit", "--model", model_file, "--landmarks", work / "squat-first.json",
        "--out", work / "cli-squat", *seq.scan_files)
    theirs = json.loads((work / "cli-squat/result.json").read_text())
    for k, v in mine.measurements.items():
        assert v == pytest.approx(theirs["measurements"][k], abs=1e-9), k
    for i, f in enumerate(theirs["frames"]):
        assert np.allclose(mine.postures[i]["vector"], f["posture"]["vector"], atol=1e-9)
        predicted = np.array([f["landmarks"][n] for n in bodyshape.LANDMARK_NAMES])
        assert np.allclose(np.stack([mine.frames[i].landmarks[n]
                                     for n in bodyshape.LANDMARK_NAMES]), predicted, atol=1e-9)


def test_fit_result_contents(python_fit, model, scan_set):
    r = python_fit
    n = model.num_vertices
    assert r.body_standard.shape == (n, 3) and r.faces.shape == model.faces.shape
    assert len(r.bodies) == len(r.postures) == len(r.frames) == 1 and r.failed == 0
    assert r.postures[0]["rotations"].shape == (17, 3)
    assert r.joints.shape == (18, 3)
    assert set(r.measurements) == {"height", "chest", "waist", "hip"}
    assert r.quality["flags"].keys() and isinstance(r.warnings, list)
    assert r.timings["total"] > 0 and len(r.timings["frames"]) == 1
    # measure() of the standard body is the fit's measurement of it.
    assert bodyshape.measure(model, r.body_standard) == r.measurements
    # A plausible estimate of the true body under the clothes.
    assert abs(r.measurements["height"] - scan_set.measurements["height"]) < 0.1


def test_fit_save_writes_the_cli_files(python_fit, cli_fit, work):
    python_fit.save(work / "py-fit")
    mine = json.loads((work / "py-fit/result.json").read_text())
    theirs = json.loads((cli_fit / "result.json").read_text())
    assert mine["format"] == theirs["format"] and mine["mode"] == "postures"
    for k in theirs["measurements"]:
        assert mine["measurements"][k] == pytest.approx(theirs["measurements"][k], abs=1e-9)
    for f in ["body_standard.ply", "frames/000.ply", "motion.bvh"]:
        assert (work / "py-fit" / f).exists()


def test_fit_from_files_equals_fit_from_arrays(model_file, scan_set, work, python_fit):
    r = bodyshape.fit(str(model_file), scan_set.scan_files, work / "scan/truth/landmarks.json",
                      mode="postures")
    assert r.measurements == python_fit.measurements


def test_fit_releases_the_gil(model, scan_set):
    done = threading.Event()
    results = []

    def run():
        results.append(bodyshape.fit(model, scan_set.scans, scan_set.landmarks[0],
                                     mode="postures", fit_shape=False))
        done.set()

    t = threading.Thread(target=run)
    t.start()
    ticks = 0
    while not done.wait(0.001):
        ticks += 1  # runs only while the fit does not hold the GIL
    t.join()
    assert results and results[0].failed == 0
    assert ticks > 20


def test_progress_callback_sees_every_frame(model, scan_set):
    seen = []
    bodyshape.fit(model, scan_set.scans, scan_set.landmarks, mode="postures", fit_shape=False,
                  progress=lambda f: seen.append((f.index, f.ok)))
    assert seen == [(0, True)]


def test_fit_errors(model, scan_set, work):
    scans, lms = scan_set.scans, scan_set.landmarks
    far = {k: v + np.array([0.0, 0.0, 0.5]) for k, v in lms[0].items()}
    with pytest.raises(ValueError, match="head_top"):
        bodyshape.fit(model, scans, far, mode="postures")
    with pytest.raises(ValueError, match="unknown option 'smoothing'"):
        bodyshape.fit(model, scans, lms, mode="postures", smoothing=2)
    with pytest.raises(ValueError, match="fit mode"):
        bodyshape.fit(model, scans, lms, mode="static")
    with pytest.raises(ValueError, match="one set per scan"):
        bodyshape.fit(model, scans, [lms[0], lms[0]], mode="postures")
    with pytest.raises(ValueError, match="^weights:"):
        bodyshape.fit(model, scans, lms, mode="postures", weights=[1, 2])
    with pytest.raises(ValueError, match="^fit_shape:"):
        bodyshape.fit(model, scans, lms, mode="postures", fit_shape="no")
    with pytest.raises(ValueError, match="^weights:"):
        bodyshape.fit(model, scans, lms, mode="postures", weights="1")
    with pytest.raises(ValueError, match="^max_landmark_distance:"):
        bodyshape.fit(model, scans, lms, mode="postures", max_landmark_distance=float("nan"))
    with pytest.raises(ValueError, match="clothing"):
        bodyshape.fit(model, scans, lms, mode="postures", clothing="naked")
    with pytest.raises(ValueError, match="^clothing:"):
        bodyshape.fit(model, scans, lms, mode="postures", clothing=1)
    with pytest.raises(ValueError, match="^scan_smoothing:"):
        bodyshape.fit(model, scans, lms, mode="postures", scan_smoothing=-1)
    with pytest.raises(ValueError, match="^model:"):
        bodyshape.fit(42, scans, lms)
    with pytest.raises(ValueError, match="^scans"):
        bodyshape.fit(model, [], lms)
    with pytest.raises(ValueError, match=r"^scans\[0\]\[1\] \(F\)"):
        bodyshape.fit(model, [(scans[0][0], scans[0][1] + 10**7)], lms)
    mirrored = dict(lms[0])
    for a, b in [("acromion_l", "acromion_r"), ("elbow_l", "elbow_r"), ("wrist_l", "wrist_r"),
                 ("knee_l", "knee_r"), ("ankle_l", "ankle_r")]:
        mirrored[a], mirrored[b] = lms[0][b], lms[0][a]
    with pytest.raises(ValueError, match="mirrored"):
        bodyshape.fit(model, scans, mirrored, mode="postures")
    with pytest.raises(OSError, match="missing.ply"):
        bodyshape.fit(model, [work / "missing.ply"], lms)
    with pytest.raises(ValueError, match="^V:"):
        bodyshape.measure(model, np.zeros((10, 3)))
