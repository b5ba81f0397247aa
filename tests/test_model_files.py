"""Hostile model files: each is crafted here and must be refused with a ValueError naming the file
and the field, before anything large is allocated and without unpickling anything."""

import io
import json
import os
import pickle
import threading
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta import FQI, LSPI
from sb3_adelta.learners.fqi import TreeEnsemble
from sb3_adelta.linear.basis import MAX_FEATURES, RBFBasis


@pytest.fixture(scope="module")
def lspi_file(tmp_path_factory):
    model = LSPI(env="DiscretePendulum-v0", seed=0)
    model.learn(0, n_episodes=50)
    path = tmp_path_factory.mktemp("lspi") / "lspi.zip"
    model.save(path)
    return path


@pytest.fixture(scope="module")
def trees_file(tmp_path_factory):
    model = FQI(env="DiscretePendulum-v0", seed=0, regressor="extra_trees", n_estimators=3, n_iterations=2)
    model.learn(0, n_episodes=20)
    path = tmp_path_factory.mktemp("trees") / "trees.zip"
    model.save(path)
    return path


def members(path):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(str(arrays.pop("config"))), arrays


def npy_bytes(array):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def write(path, config, arrays, raw=None):
    """A model file member by member; ``raw`` members are written byte for byte (crafted headers)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("config.npy", npy_bytes(np.array(json.dumps(config))))
        for name, value in arrays.items():
            z.writestr(name + ".npy", npy_bytes(value))
        for name, data in (raw or {}).items():
            z.writestr(name, data)
    return path


def header_only(shape, dtype="<f8"):
    """An .npy header that declares ``shape`` with no data behind it."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def refused(cls, path, *fields):
    with pytest.raises(ValueError) as info:
        cls.load(path)
    message = str(info.value)
    assert str(path) in message, message
    for field in fields:
        assert field in message, message
    return message


# ------------------------------------------------------------------ not a model at all
@pytest.mark.parametrize("content", ["random", "pickle", "empty zip", "numpy pickle"])
def test_foreign_files_are_not_models(content, tmp_path):
    path = tmp_path / "x.zip"
    if content == "random":
        path.write_bytes(np.random.default_rng(0).bytes(4000))
    elif content == "pickle":
        path.write_bytes(pickle.dumps({"weights": [1.0, 2.0]}))
    elif content == "empty zip":
        zipfile.ZipFile(path, "w").close()
    else:  # an .npz whose config needs unpickling
        with zipfile.ZipFile(path, "w") as z:
            buf = io.BytesIO()
            np.save(buf, np.array([{"format": "sb3-adelta-model"}], dtype=object), allow_pickle=True)
            z.writestr("config.npy", buf.getvalue())
    message = refused(LSPI, path, "not a")
    assert "sb3-adelta model" in message and "allow_pickle" not in message


# ------------------------------------------------------------------ what is not a regular file
def load_in_time(cls, path, seconds=10.0):
    """``cls.load(path)``'s exception, from a thread that must finish within ``seconds``."""
    outcome = {}

    def run():
        try:
            cls.load(path)
        except BaseException as err:  # noqa: BLE001  (handed to the test)
            outcome["error"] = err

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():  # blocked opening a FIFO: give it a writer that closes at once, so it ends
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        thread.join(seconds)
        pytest.fail(f"{cls.__name__}.load({path}) was still waiting after {seconds} s")
    return outcome.get("error")


@pytest.mark.parametrize("cls", [LSPI, FQI])
def test_a_fifo_is_refused_without_waiting_for_a_writer(cls, tmp_path):
    fifo = tmp_path / "model.zip"
    os.mkfifo(fifo)
    error = load_in_time(cls, fifo)
    assert isinstance(error, ValueError) and str(fifo) in str(error) and "regular file" in str(error), error


@pytest.mark.parametrize("cls", [LSPI, FQI])
@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_an_endless_device_is_refused_before_it_is_read(cls, device):
    refused(cls, Path(device), "not a regular file")


def test_a_symlink_to_a_model_file_still_loads(lspi_file, tmp_path):
    link = tmp_path / "linked.zip"
    link.symlink_to(lspi_file)  # an input may be reached through a link; only its target's kind matters
    np.testing.assert_array_equal(LSPI.load(link).weights, LSPI.load(lspi_file).weights)


# ------------------------------------------------------------------ declared sizes
def test_rbf_grid_of_a_trillion_gaussians_is_refused_before_it_is_built(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    config["basis"] = {"type": "rbf", "centers": [list(range(10))] * 12, "sigma2": 1.0}  # 10^12 Gaussians
    refused(LSPI, write(tmp_path / "grid.zip", config, arrays), "basis", "MAX_FEATURES")
    with pytest.raises(ValueError, match="MAX_FEATURES"):
        RBFBasis([list(range(10))] * 12)
    assert MAX_FEATURES < 10**12


def test_header_declaring_billions_of_weights_is_refused_before_reading(lspi_file, tmp_path):
    config, _ = members(lspi_file)
    path = write(tmp_path / "big.zip", config, {}, raw={"weights.npy": header_only((3_000_000_000,))})
    refused(LSPI, path, "weights", "shape")


def test_header_declaring_billions_of_tree_nodes_is_refused_before_reading(trees_file, tmp_path):
    config, arrays = members(trees_file)
    del arrays["tree_left"]
    path = write(tmp_path / "big.zip", config, arrays, raw={"tree_left.npy": header_only((3_000_000_000,), "<i8")})
    refused(FQI, path, "tree_left", "bytes")


@pytest.mark.parametrize("field,value", [
    ("observation_shape", [10**9]), ("observation_shape", [2, 2]), ("observation_shape", ["2"]),
    ("n_actions", 10**12), ("n_actions", 0), ("n_actions", True),
])
def test_absurd_declared_spaces_are_refused(field, value, lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    refused(LSPI, write(tmp_path / "s.zip", {**config, field: value}, arrays), field)


def test_extra_members_are_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    zeros = np.zeros(1 << 20, dtype=np.uint8)  # deflates to a few KB, as a bomb of GBs would
    path = write(tmp_path / "extra.zip", config, {**arrays, "payload": zeros})
    refused(LSPI, path, "unexpected", "payload")
    path = write(tmp_path / "raw.zip", config, arrays, raw={"notes.txt": b"hello"})
    refused(LSPI, path, "unexpected", "notes.txt")


def test_member_longer_than_its_header_is_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    padded = npy_bytes(arrays["weights"]) + bytes(1 << 20)  # a valid header, then a MB of padding
    path = write(tmp_path / "padded.zip", config, {}, raw={"weights.npy": padded})
    refused(LSPI, path, "weights", "declares")


def test_missing_and_truncated_members_are_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    refused(LSPI, write(tmp_path / "none.zip", config, {}), "missing", "weights")
    short = npy_bytes(arrays["weights"])[:-8]
    refused(LSPI, write(tmp_path / "short.zip", config, {}, raw={"weights.npy": short}), "weights")


def test_oversized_config_is_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    config["padding"] = "x" * (2 << 20)
    refused(LSPI, write(tmp_path / "c.zip", config, arrays), "config")


# ------------------------------------------------------------------ non-finite numbers
def test_nan_and_inf_weights_are_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    for bad in (np.nan, np.inf):
        w = arrays["weights"].copy()
        w[3] = bad
        refused(LSPI, write(tmp_path / "w.zip", config, {"weights": w}), "finite")


def test_nan_rbf_centres_are_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    config["basis"]["centers"][0][1] = float("nan")  # json writes NaN and reads it back
    refused(LSPI, write(tmp_path / "c.zip", config, arrays), "basis", "finite")


@pytest.mark.parametrize("array,index", [("tree_value", 0), ("tree_threshold", 0)])
def test_non_finite_tree_numbers_are_refused(array, index, trees_file, tmp_path):
    config, arrays = members(trees_file)
    arrays[array] = arrays[array].copy()
    arrays[array][index] = np.inf  # node 0 is the first tree's root, an inner node
    refused(FQI, write(tmp_path / "t.zip", config, arrays), "finite")


# ------------------------------------------------------------------ tree structure
def tampered_trees(trees_file, tmp_path, change):
    config, arrays = members(trees_file)
    arrays = {k: v.copy() for k, v in arrays.items()}
    change(arrays)
    return write(tmp_path / "t.zip", config, arrays)


def first_inner_child(arrays):
    """An inner node below the first root: its left child is an inner node too."""
    left = arrays["tree_left"]
    return next(i for i in range(1, len(left)) if left[i] >= 0 and left[left[i]] >= 0)


def test_a_cycle_in_the_tree_links_is_refused(trees_file, tmp_path):
    def cycle(a):
        node = first_inner_child(a)
        a["tree_left"][a["tree_left"][node]] = node  # the child now points back up: predict() would never end
    refused(FQI, tampered_trees(trees_file, tmp_path, cycle), "forward")


def test_a_node_reached_twice_is_refused(trees_file, tmp_path):
    def shared(a):
        root = a["tree_roots"][0]
        a["tree_right"][root] = a["tree_left"][root]  # both branches into one subtree
    refused(FQI, tampered_trees(trees_file, tmp_path, shared), "exactly once")


def test_a_split_on_a_missing_input_is_refused(trees_file, tmp_path):
    def feature(a):
        a["tree_feature"][a["tree_roots"][0]] = 3  # pendulum (θ, θ̇) plus the action: inputs 0..2
    refused(FQI, tampered_trees(trees_file, tmp_path, feature), "features")


def test_a_half_leaf_is_refused(trees_file, tmp_path):
    def half(a):
        a["tree_right"][a["tree_roots"][0]] = -1
    refused(FQI, tampered_trees(trees_file, tmp_path, half), "children")


def test_the_untampered_files_still_load(lspi_file, trees_file):
    obs = np.array([[0.1, -0.2], [0.0, 0.5]])
    assert LSPI.load(lspi_file).predict(obs)[0].shape == (2,)
    model = FQI.load(trees_file)
    assert isinstance(model.policy.ensemble, TreeEnsemble) and model.predict(obs)[0].shape == (2,)


@pytest.mark.parametrize("name", ["lspi_pendulum", "lspi_bicycle", "fqi_linear_pendulum", "fqi_trees_pendulum"])
def test_model_files_written_by_the_first_layout_still_load(name):
    # tests/data/model_files holds files written before the package was split into subpackages, with the
    # Q-values they gave: the file format is a contract, whatever moves inside the package
    from pathlib import Path

    folder = Path(__file__).parent / "data" / "model_files"
    expected = json.loads((folder / "expected.json").read_text())[name]
    model = {"LSPI": LSPI, "FQI": FQI}[expected["algorithm"]].load(folder / f"{name}.zip")
    obs = np.asarray(expected["obs"], dtype=np.float32)
    np.testing.assert_allclose(model.q_values(obs), expected["q"], rtol=1e-12, atol=1e-12)
    model = type(model).load(folder / f"{name}.zip", env=gym.make(expected["env"]))
    np.testing.assert_array_equal(model.predict(obs)[0], np.argmax(expected["q"], axis=1))
