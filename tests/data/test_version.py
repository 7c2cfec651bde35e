"""The environment a result records: library versions and the code's git revision."""

import re

import numpy as np
import scipy

from p2p_data.version import DEPENDENCIES, code_revision, environment


def test_environment_names_every_dependency_with_its_installed_version():
    env = environment()
    assert set(DEPENDENCIES) <= set(env) and env["numpy"] == np.__version__
    assert env["scipy"] == scipy.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", env["python"])


def test_code_revision_is_a_commit_or_says_unknown():
    rev = code_revision()
    assert rev == "unknown" or re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", rev), rev
