"""Training runs: the run directory, the one episode loop, checkpoints, and `train`."""

from chaos_mj.training.config import RunConfig  # noqa: F401
from chaos_mj.training.run_dir import RunDirectory  # noqa: F401
from chaos_mj.training.train import (  # noqa: F401 (the package API)
    LoadedAgent, RunResult, default_run_dir, load_agent, make_agent, make_env, read_metrics,
    read_run_config, seeds_for, start_from, train,
)
