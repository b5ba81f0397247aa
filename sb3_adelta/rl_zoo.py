"""What rl-baselines3-zoo reads, handled without running anything a file says.

A YAML entry names a class (``replay_buffer_class``, DQN's ``policy``) in a spelling both readers resolve:
rl_zoo3 evaluates a ``replay_buffer_class`` text in its own module and imports a dotted ``policy``;
sb3-adelta looks the text up among :func:`named_class_spellings` of the few classes an entry may name.
"""

from __future__ import annotations

from typing import Any

__all__ = ["named_class", "named_class_spellings", "named_classes", "rl_zoo_spelling"]

# ------------------------------------------------------------------ the classes a YAML entry names

def named_classes(key: str) -> tuple[type, ...]:
    """The classes a YAML ``replay_buffer_class`` or ``policy`` may name, besides SB3's policy aliases."""
    if key == "replay_buffer_class":
        from stable_baselines3.common.buffers import ReplayBuffer

        from sb3_adelta.learners.buffers import MirroredReplayBuffer

        return ReplayBuffer, MirroredReplayBuffer
    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    return (LinearDQNPolicy,)


def rl_zoo_spelling(cls: type) -> str:
    """``importlib.import_module('<module>').<name>``: how rl_zoo3, which evaluates a ``replay_buffer_class``
    text in its own module, finds ``cls``."""
    return f"importlib.import_module('{cls.__module__}').{cls.__name__}"


def named_class_spellings(cls: type) -> tuple[str, ...]:
    """How a YAML entry may name ``cls``: its name; its dotted path (what rl_zoo3 imports for ``policy``);
    :func:`rl_zoo_spelling`; an sb3-adelta class also through the package, ``sb3_adelta.<name>``."""
    modules = [cls.__module__, *(["sb3_adelta"] if cls.__module__.startswith("sb3_adelta.") else [])]
    return (cls.__name__, *(f"{module}.{cls.__name__}" for module in modules),
            *(f"importlib.import_module({q}{module}{q}).{cls.__name__}" for module in modules for q in "'\""))


def named_class(key: str, value: Any) -> type | None:
    """The class of :func:`named_classes` that ``value`` spells (None if none): looked up, never imported
    from the text nor evaluated."""
    if not isinstance(value, str):
        return None
    return next((cls for cls in named_classes(key) if value in named_class_spellings(cls)), None)
