"""Hostile model files: each is crafted here and must be refused with a ValueError naming the file
and the field, before anything large is allocated and without unpickling anything."""

import functools
import io
import json
import os
import pickle
import struct
import threading
import tracemalloc
import zipfile
import zlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta import FQI, LSPI
from sb3_adelta.learners.fqi import TreeEnsemble
from sb3_adelta.linear import modelfile
from sb3_adelta.linear.basis import MAX_FEATURES, RBFBasis
from sb3_adelta.linear.qfunctions import MAX_TREE_DEPTH, MAX_WEIGHTS, TREE_ARRAYS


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
    """A model file member by member; ``raw`` members are written byte for byte (crafted headers), and a
    ``config`` that is a str is the config's text as it is."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("config.npy", npy_bytes(np.array(config if isinstance(config, str) else json.dumps(config))))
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


@pytest.mark.parametrize("value,shown", [('"lots"', "'lots'"), ("1e999", "inf"), ("9" * 5000, "too long"),
                                         ("[1]", "[1]"), ("-1", "-1"), ("true", "True"), ("2.5", "2.5")])
def test_num_timesteps_must_be_a_count(value, shown, lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    text = json.dumps({**config, "num_timesteps": "N"}).replace('"num_timesteps": "N"', f'"num_timesteps": {value}')
    path = write(tmp_path / "n.zip", text, arrays)
    message = refused(LSPI, path, shown)
    assert "num_timesteps" in message or "too long" in message, message  # a number Python will not convert


@pytest.mark.parametrize("depth", [10**5, 33])  # 33: one level more than a config may have
def test_a_config_nested_too_deep_is_refused(depth, lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    nested = "[" * depth + "]" * depth  # 10^5 levels: deeper than Python's JSON parser recurses
    text = json.dumps({**config, "hyperparameters": "H"}).replace('"hyperparameters": "H"',
                                                                   f'"hyperparameters": {{"symmetry": {nested}}}')
    refused(LSPI, write(tmp_path / "deep.zip", text, arrays), "config", "nests", "32")


def test_format_version_must_be_the_integer(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    refused(LSPI, write(tmp_path / "v.zip", {**config, "format_version": True}, arrays), "format version")


def test_oversized_config_is_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    config["padding"] = "x" * (2 << 20)
    refused(LSPI, write(tmp_path / "c.zip", config, arrays), "config")


# ------------------------------------------------------------------ the budget, checked before any data is read
_ZEROS = bytes(1 << 24)


@functools.cache
def _deflated_zeros(header, n_zeros):
    """(crc32, deflate stream) of ``header`` followed by ``n_zeros`` zero bytes. Each full flush
    resets the compressor, so the 16 MiB blocks deflate to the same bytes and are compressed once."""
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    head = c.compress(header) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(_ZEROS) + c.flush(zlib.Z_FULL_FLUSH)
    blocks, rest = divmod(n_zeros, len(_ZEROS))
    tail = c.compress(_ZEROS[:rest]) + c.flush(zlib.Z_FULL_FLUSH) + c.flush(zlib.Z_FINISH)
    crc = zlib.crc32(header)
    for _ in range(blocks):
        crc = zlib.crc32(_ZEROS, crc)
    return zlib.crc32(_ZEROS[:rest], crc), head + block * blocks + tail


def zero_bomb(path, config, declared):
    """A valid model file whose arrays (name → (dtype, shape)) hold only zeros, deflated about 1000:1:
    gigabytes of arrays in a few MB, written member by member as a zip writer would."""
    members = [("config.npy", npy_bytes(np.array(json.dumps(config))))]
    members += [(name + ".npy", header_only(shape, dtype), int(np.prod(shape)) * np.dtype(dtype).itemsize)
                for name, (dtype, shape) in declared.items()]
    local, directory = bytearray(), bytearray()
    for name, header, *zeros in members:
        crc, data = _deflated_zeros(header, zeros[0] if zeros else 0)
        size, raw = len(header) + (zeros[0] if zeros else 0), name.encode()
        fields = (20, 0, 8, 0, 33, crc, len(data), size, len(raw))
        directory += struct.pack("<4s2H2HHHLLLHHHHHLL", b"PK\x01\x02", 20, *fields, 0, 0, 0, 0, 0, len(local)) + raw
        local += struct.pack("<4sHHHHHLLLHH", b"PK\x03\x04", *fields, 0) + raw + data
    end = struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, len(members), len(members), len(directory), len(local), 0)
    path.write_bytes(bytes(local + directory + end))
    return path


def peak_while_refused(cls, path, *fields):
    """The most memory Python and numpy held while ``cls.load(path)`` was refused."""
    tracemalloc.start()
    try:
        refused(cls, path, *fields)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_gib_of_lspi_weights_in_a_few_mb_is_refused_before_reading(lspi_file, tmp_path, monkeypatch):
    # a 316 x 316 RBF grid (under MAX_FEATURES) for 1344 actions: 99857 x 1344 weights, 1.07 GB, under
    # the 1 GiB a single array could have, deflated into 1 MB
    config, _ = members(lspi_file)
    grid = np.linspace(-1.0, 1.0, 316).tolist()
    config = {**config, "n_actions": 1344, "basis": {"type": "rbf", "centers": [grid, grid], "sigma2": 1.0}}
    path = zero_bomb(tmp_path / "bomb.zip", config, {"weights": ("<f8", (99857 * 1344,))})
    assert path.stat().st_size < 2 << 20
    assert peak_while_refused(LSPI, path, "weights", "expand") < 64 << 20
    # however well the member deflates: the config alone implies more weights than a model may have
    monkeypatch.setattr(modelfile, "MAX_COMPRESSION_RATIO", 10**6)
    assert 99857 * 1344 > MAX_WEIGHTS
    assert peak_while_refused(LSPI, path, "99857 features", "1344 actions", "MAX_WEIGHTS") < 64 << 20


def test_six_gib_of_tree_nodes_in_a_few_mb_are_refused_before_reading(trees_file, tmp_path):
    config, _ = members(trees_file)
    n = 99857 * 1344  # 1.07 GB per array; the LSPI bomb's length, so the deflated zeros are made once
    declared = {k: ("<f8" if k in ("tree_threshold", "tree_value") else "<i8", (n,))
                for k in ("tree_left", "tree_right", "tree_feature", "tree_threshold", "tree_value", "tree_roots")}
    path = zero_bomb(tmp_path / "bomb.zip", config, declared)
    assert path.stat().st_size < 8 << 20
    assert peak_while_refused(FQI, path, "tree_", "expand") < 16 << 20


def test_node_arrays_that_disagree_on_the_node_count_are_refused_before_reading(trees_file, tmp_path, monkeypatch):
    monkeypatch.setattr(modelfile, "MAX_COMPRESSION_RATIO", 10**6)  # only the node count is wrong here
    config, arrays = members(trees_file)
    n = 1 << 24  # 128 MiB of each node array, but one short tree_value
    declared = {k: ("<f8" if k == "tree_threshold" else "<i8", (n,)) for k in ("tree_left", "tree_right",
                                                                                "tree_feature", "tree_threshold")}
    path = zero_bomb(tmp_path / "bomb.zip", config, {**declared, "tree_value": ("<f8", (n - 1,)),
                                                      "tree_roots": ("<i8", (3,))})
    assert peak_while_refused(FQI, path, "tree_value", "tree_left", "agree") < 16 << 20


def test_the_arrays_together_must_fit_the_model_budget(trees_file, tmp_path, monkeypatch):
    config, arrays = members(trees_file)
    total = sum(a.nbytes for a in arrays.values())
    monkeypatch.setattr(modelfile, "MAX_MODEL_BYTES", total)  # less than the arrays and the config together
    refused(FQI, write(tmp_path / "t.zip", config, arrays), "bytes", str(total))


def test_array_data_is_read_into_its_array_without_a_second_copy(tmp_path):
    weights = np.random.default_rng(0).normal(size=1 << 22)  # 32 MiB
    path = tmp_path / "large.zip"
    with open(path, "wb") as f:
        np.savez(f, weights=weights, config=np.array("{}"))
    with modelfile.ModelArchive(path) as archive:
        tracemalloc.start()
        try:
            read = archive.arrays({"weights": modelfile.ArraySpec("f", (len(weights),))})["weights"]
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    np.testing.assert_array_equal(read, weights)
    assert peak < 1.25 * weights.nbytes, peak


def rewrite_directory(path, member, offset, value):
    """Overwrite the 4-byte field at ``offset`` of ``member``'s central-directory entry (20: its
    compressed size, 24: its size), as a forger would."""
    data = bytearray(path.read_bytes())
    entry = struct.unpack_from("<L", data, len(data) - 6)[0]  # the end record's directory offset
    while data[entry + 46 : entry + 46 + len(member)] != member.encode():
        entry += 46 + sum(struct.unpack_from("<3H", data, entry + 28))  # name, extra and comment lengths
    struct.pack_into("<L", data, entry + offset, value)
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("forgery", ["members", "duplicate", "method", "past the end", "stored"])
def test_the_zip_directory_is_held_to_the_budget(forgery, lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    everything = {**arrays, "config": np.array(json.dumps(config))}
    path = tmp_path / "z.zip"
    if forgery == "members":  # 200000 directory entries, refused from the end record before zipfile parses them
        data = write(path, config, arrays).read_bytes()
        size, start = struct.unpack_from("<LL", data, len(data) - 10)
        directory = data[start : start + size] * 100_000
        end = struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, 0xFFFF, 0xFFFF, len(directory), start, 0)
        path.write_bytes(data[:start] + directory + end)
        assert peak_while_refused(LSPI, path, "members", "zip directory") < 4 << 20
    elif forgery == "duplicate":  # a second weights.npy: which one counts must not be the zip library's choice
        with zipfile.ZipFile(path, "w") as z, pytest.warns(UserWarning, match="Duplicate"):
            for name, value in everything.items():
                z.writestr(name + ".npy", npy_bytes(value))
            z.writestr("weights.npy", npy_bytes(np.zeros_like(arrays["weights"])))
        refused(LSPI, path, "each once")
    elif forgery == "method":  # numpy stores or deflates; other codecs are not part of the format
        with zipfile.ZipFile(path, "w", zipfile.ZIP_LZMA) as z:
            for name, value in everything.items():
                z.writestr(name + ".npy", npy_bytes(value))
        refused(LSPI, path, "weights.npy", "stored or deflated")
    elif forgery == "past the end":  # a compressed size of 2 GiB in a file of a few KB
        refused(LSPI, rewrite_directory(write(path, config, arrays), "weights.npy", 20, 1 << 31), "past the end")
    else:  # a stored member whose two sizes disagree
        with open(path, "wb") as f:
            np.savez(f, **everything)
        refused(LSPI, rewrite_directory(path, "weights.npy", 24, 1 << 20), "weights.npy", "stored")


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


@pytest.mark.parametrize("exponent", [400, 10**15])
def test_a_polynomial_that_overflows_on_the_observation_box_is_refused_at_load(exponent, lspi_file, tmp_path):
    config, _ = members(lspi_file)
    config["basis"] = {"type": "polynomial", "exponents": [[0, 0], [exponent, 0], [0, 1]]}  # θ^p: finite weights,
    path = write(tmp_path / "p.zip", config, {"weights": np.tile([0.5, 1e-3, -0.2], 3)})  # Q inf for |θ| > 1
    refused(LSPI, path, "basis", f"exponents [{exponent}, 0]", "observation box")  # no env: float32's range
    env = gym.make("DiscretePendulum-v0")  # θ within ±π: π^400 = 7e198 is finite, π^(10^15) is not
    if exponent == 400:
        model = LSPI.load(path, env=env)
        corners = np.array([[np.pi, 1e6], [-np.pi, -1e6]], dtype=np.float32)
        assert np.all(np.isfinite(model.q_values(corners)))
    else:
        with pytest.raises(ValueError, match="observation box"):
            LSPI.load(path, env=env)


def test_weights_that_overflow_a_bounded_basis_are_refused(lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    huge = np.full_like(arrays["weights"], 1e308)  # every one finite; their sum over the features is not
    refused(LSPI, write(tmp_path / "w.zip", config, {"weights": huge}), "weights", "|Q|")


@pytest.mark.parametrize("change,field", [
    ({"sigma2": 5e-324}, "sigma2"),  # 0.5 / σ² = inf, and 0 · inf = NaN at every centre
    ({"centers": [[1e300, 0.0], [0.0]], "scales": [1e-10, 1.0]}, "centers"),  # μ / scale = inf: inf − inf = NaN
])
def test_rbf_settings_that_make_nan_features_are_refused(change, field, lspi_file, tmp_path):
    config, arrays = members(lspi_file)
    config["basis"] = {"type": "rbf", "centers": [[-1.0, 0.0], [0.0]], "sigma2": 1.0, **change}
    k = 2 * 1 + 1
    refused(LSPI, write(tmp_path / "r.zip", config, {"weights": np.ones(3 * k)}), "basis", field)


def test_tree_values_whose_mean_overflows_are_refused(trees_file, tmp_path):
    config, arrays = members(trees_file)
    arrays = {**arrays, "tree_value": np.full_like(arrays["tree_value"], 1e308)}  # the sum over 3 trees is inf
    refused(FQI, write(tmp_path / "t.zip", config, arrays), "tree values", "1e+300")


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


def chain(depth):
    """A valid one-tree forest shaped as a chain: inner node 2i splits into leaf 2i + 1 and node 2i + 2."""
    n = 2 * depth + 1
    left, right = np.full(n, -1), np.full(n, -1)
    left[0:-1:2], right[0:-1:2] = np.arange(1, n, 2), np.arange(2, n, 2)
    feature = np.where(left >= 0, 0, -2)
    return dict(zip(TREE_ARRAYS, (left, right, feature, np.linspace(-1.0, 1.0, n), np.zeros(n), np.array([0])),
                    strict=True))


def test_a_tree_deeper_than_the_bound_is_refused_however_valid():
    TreeEnsemble(*chain(MAX_TREE_DEPTH).values(), n_inputs=3)  # as deep as allowed: a forest, accepted
    for depth in (MAX_TREE_DEPTH + 1, 10**6):  # 10^6 levels: seconds per predict() were it loaded
        with pytest.raises(ValueError, match=f"at most {MAX_TREE_DEPTH} levels deep"):
            TreeEnsemble(*chain(depth).values(), n_inputs=3)


def test_a_chain_forest_is_refused_at_load(trees_file, tmp_path):
    config, _ = members(trees_file)
    arrays = chain(4 * MAX_TREE_DEPTH)
    refused(FQI, write(tmp_path / "chain.zip", config, arrays), "levels deep", str(MAX_TREE_DEPTH))


def test_the_untampered_files_still_load(lspi_file, trees_file):
    obs = np.array([[0.1, -0.2], [0.0, 0.5]])
    assert LSPI.load(lspi_file).predict(obs)[0].shape == (2,)
    model = FQI.load(trees_file)
    assert isinstance(model.policy.ensemble, TreeEnsemble) and model.predict(obs)[0].shape == (2,)


@pytest.mark.parametrize("name", ["lspi_pendulum", "lspi_bicycle", "fqi_linear_pendulum", "fqi_trees_pendulum",
                                  "lspi_decoupled_bicycle"])
def test_model_files_written_by_the_first_layout_still_load(name):
    # tests/data/model_files holds files written before the package was split into subpackages, and the
    # first file of a decoupled Q, with the Q-values they gave: the file format is a contract, whatever
    # moves inside the package
    from pathlib import Path

    folder = Path(__file__).parent / "data" / "model_files"
    expected = json.loads((folder / "expected.json").read_text())[name]
    model = {"LSPI": LSPI, "FQI": FQI}[expected["algorithm"]].load(folder / f"{name}.zip")
    obs = np.asarray(expected["obs"], dtype=np.float32)
    np.testing.assert_allclose(model.q_values(obs), expected["q"], rtol=1e-12, atol=1e-12)
    model = type(model).load(folder / f"{name}.zip", env=gym.make(expected["env"]))
    np.testing.assert_array_equal(model.predict(obs)[0], np.argmax(expected["q"], axis=1))
