"""Checkpoints: a learner's whole state plus the task's generator, at an episode boundary.

One ``.npz`` file per checkpoint, ``checkpoints/ep000250.npz``, written to a temporary name and
renamed, so a crash never leaves a half-written checkpoint under a real name. Loading checks
everything and raises `UserError` with one line on a missing or corrupt file.
"""

from __future__ import annotations

import dataclasses
import os
import re
import zipfile
from pathlib import Path

import numpy as np

from chaos_mj.errors import UserError

FORMAT_VERSION = 1
_AGENT = "agent."
_NAME = re.compile(r"^ep(\d{6,})\.npz$")


@dataclasses.dataclass
class Snapshot:
    episode: int
    env_steps: int
    agent_state: dict
    task_random_state: tuple | None


def snapshot(agent, env, episode: int, env_steps: int) -> Snapshot:
    """Copies of everything needed to continue from here (agent state, task generator)."""
    random_state = env.task.random.get_state() if env is not None else None
    return Snapshot(episode, env_steps, agent.state_dict(), random_state)


def save(ckpt_dir: Path, agent, env, episode: int, env_steps: int) -> Path:
    return save_snapshot(ckpt_dir, snapshot(agent, env, episode, env_steps))


def path_of(ckpt_dir: Path, episode: int) -> Path:
    """Where the checkpoint of `episode` lives in ``ckpt_dir`` (whether or not it exists)."""
    return Path(ckpt_dir) / f"ep{episode:06d}.npz"


def save_snapshot(ckpt_dir: Path, snap: Snapshot) -> Path:
    ckpt_dir = Path(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    arrays = {f"{_AGENT}{key}": np.asarray(value) for key, value in snap.agent_state.items()}
    arrays.update(format_version=np.array(FORMAT_VERSION), episode=np.array(snap.episode),
                  env_steps=np.array(snap.env_steps))
    if snap.task_random_state is not None:
        kind, keys, pos, has_gauss, cached = snap.task_random_state
        arrays.update(task_random_keys=np.asarray(keys, dtype=np.uint32),
                      task_random_pos=np.array(pos), task_random_has_gauss=np.array(has_gauss),
                      task_random_cached_gaussian=np.array(cached))
    path = path_of(ckpt_dir, snap.episode)
    tmp = ckpt_dir / f".{path.name}.tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def latest(ckpt_dir: Path) -> Path:
    """The checkpoint with the highest episode number in ``ckpt_dir``."""
    ckpt_dir = Path(ckpt_dir)
    found = sorted((int(m.group(1)), p) for p in ckpt_dir.glob("ep*.npz")
                   if (m := _NAME.match(p.name)))
    if not found:
        raise UserError(f"no checkpoint in {ckpt_dir}")
    return found[-1][1]


def episodes_saved(ckpt_dir: Path) -> list[int]:
    return sorted(int(m.group(1)) for p in Path(ckpt_dir).glob("ep*.npz")
                  if (m := _NAME.match(p.name)))


def load(path: Path) -> Snapshot:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise UserError(f"checkpoint {path} is corrupt or not a checkpoint ({exc})") from None
    try:
        if int(arrays["format_version"]) != FORMAT_VERSION:
            raise UserError(f"checkpoint {path} has format {int(arrays['format_version'])}, "
                            f"this version reads {FORMAT_VERSION}")
        episode, env_steps = int(arrays["episode"]), int(arrays["env_steps"])
    except KeyError as exc:
        raise UserError(f"checkpoint {path} is not a chaos_mj checkpoint (no {exc})") from None
    agent_state = {k[len(_AGENT):]: v for k, v in arrays.items() if k.startswith(_AGENT)}
    random_state = None
    if "task_random_keys" in arrays:
        random_state = ("MT19937", arrays["task_random_keys"], int(arrays["task_random_pos"]),
                        int(arrays["task_random_has_gauss"]),
                        float(arrays["task_random_cached_gaussian"]))
    return Snapshot(episode, env_steps, agent_state, random_state)


def restore(snap: Snapshot, agent, env=None) -> None:
    """Load ``snap`` into ``agent`` (and the task generator of ``env``); UserError if unfit."""
    try:
        agent.load_state_dict(snap.agent_state)
    except UserError as exc:
        raise UserError(f"checkpoint does not fit this run's learner: {exc}") from None
    if env is not None and snap.task_random_state is not None:
        env.task.random.set_state(snap.task_random_state)
