"""Console scripts: thin argparse wrappers over functions that take typed configs."""
