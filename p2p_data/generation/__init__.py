"""Dataset generation: a config, its episodes, and the runs that write them to a store.

``config`` (:class:`GenConfig`: a dataset's identity; its layout and store attributes),
``episode`` (one episode from its config and index alone), ``generate`` (parallel,
resumable, crash-safe runs) and ``cluster`` (the same on a Dask cluster).
"""

from p2p_data.generation.config import GenConfig, stored_config
from p2p_data.generation.episode import record_episode
from p2p_data.generation.generate import RunOptions, generate

__all__ = ["GenConfig", "RunOptions", "generate", "record_episode", "stored_config"]
