"""The episode store, a leaf: zarr v3 arrays with a leading episode axis, commits, Dataset.

``schema`` (every array, its dtype, shape, unit and frame; the store's layout; outcome codes;
the episode record), ``episodes`` (create, open, write shards, read), ``commits`` (checksummed
markers), ``location`` (folders and fsspec URLs), ``locks`` (the writer lock), ``dataset``
(:class:`EpisodeDataset`, torch) and ``inspection`` (``p2p-data info`` / ``verify``).
Nothing here imports the simulator or a task: reading a dataset needs numpy, zarr and torch.
"""
