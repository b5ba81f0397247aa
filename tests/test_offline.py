"""Sample sets through Farama Minari and back: the same fit, the env recovered with its kwargs."""

import gymnasium as gym
import minari
import numpy as np
import pytest

from sb3_adelta import FQI, LSPI, Transitions
from sb3_adelta.learners.offline import from_minari, to_minari


@pytest.fixture(autouse=True)
def minari_home(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))  # never the user's ~/.minari


FIELDS = ("obs", "actions", "rewards", "next_obs", "terminated")
META = {"author": "sb3-adelta tests", "author_email": "tests@example.org", "code_permalink": "https://example.org"}


@pytest.mark.parametrize("env_id, kwargs, episodes", [
    ("AdaptiveDeltaPendulum-v0", {"noise": 5.0}, 40),
    ("AdaptiveDeltaBicycle-v0", {}, 30),  # 15-step episodes from random starts, cut by a truncation
])
def test_collect_to_minari_and_fit_gives_the_same_weights(env_id, kwargs, episodes):
    name = f"test/{env_id.lower()}/random-v0"
    samples = LSPI(env=gym.make(env_id, **kwargs), seed=0).collect(n_episodes=episodes)
    dataset = to_minari(samples, name, env_id, kwargs, **META)
    assert dataset.total_episodes == episodes and dataset.total_steps == len(samples)
    back = from_minari(minari.load_dataset(name))
    order = np.lexsort((np.arange(len(samples)), samples.episode_ids))  # Minari keeps them episode by episode
    ordered = Transitions(*(getattr(samples, f)[order] for f in FIELDS))
    for field in FIELDS:  # observations are float32-valued: stored exactly
        np.testing.assert_array_equal(getattr(back, field), getattr(ordered, field))
    recovered = dataset.recover_environment()
    assert recovered.spec.id == env_id and all(recovered.spec.kwargs[k] == v for k, v in kwargs.items())

    fitted = LSPI(env=gym.make(env_id, **kwargs), seed=0).fit(minari.load_dataset(name))  # a MinariDataset itself
    np.testing.assert_array_equal(fitted.weights, LSPI(env=gym.make(env_id, **kwargs), seed=0).fit(ordered).weights)


def test_fqi_fits_a_minari_dataset_and_bad_input_is_refused():
    model = FQI(env="DiscretePendulum-v0", seed=0, n_iterations=3)
    samples = model.collect(n_episodes=20)
    dataset = to_minari(samples, "test/pendulum/fqi-v0", "DiscretePendulum-v0", **META)
    assert FQI(env="DiscretePendulum-v0", seed=0, n_iterations=3).fit(dataset).weights.shape == model.weights.shape
    samples.episode_ids = None
    with pytest.raises(ValueError, match="episode_ids"):
        to_minari(samples, "test/pendulum/none-v0", "DiscretePendulum-v0")
