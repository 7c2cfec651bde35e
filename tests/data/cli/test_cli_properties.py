"""Any command line, good or bad: exit 0 with a valid config, or exit 2 with a one-line
error; never a traceback (hypothesis over ``p2p-gen --dry-run`` arguments)."""

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from p2p_data.cli.gen import main as gen_main
from p2p_data.config import from_dict
from p2p_data.generation.config import GenConfig


def _value(ints: st.SearchStrategy) -> st.SearchStrategy:
    return st.one_of(ints.map(str), st.sampled_from(["", "x", "1.5", "-", "1e3", "nan"]))


OPTIONS = {
    "--task": st.sampled_from(["shelf", "block-insertion", "ravens", ""]),
    "--setting": st.sampled_from(["full", "limited", "id", "ood", "sideways"]),
    "--split": st.sampled_from(["train", "test", "val"]),
    "--n": _value(st.integers(-3, 10**7)),
    "--seed": _value(st.integers(-3, 2**64)),
    "--views": _value(st.integers(-2, 10**4)),
    "--width": _value(st.integers(-2, 10**5)),
    "--height": _value(st.integers(-2, 10**5)),
    "--attempts": _value(st.integers(-3, 100)),
    "--shard-size": _value(st.integers(-2, 5000)),
    "--workers": _value(st.integers(-2, 512)),
    "--renderer": st.sampled_from(["tiny", "egl", "auto", "vulkan"]),
}


@st.composite
def command_lines(draw):
    keys = draw(st.lists(st.sampled_from(sorted(OPTIONS)), unique=True, max_size=6))
    argv = []
    for k in keys:
        argv += [k, draw(OPTIONS[k])]
    return argv


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=command_lines())
def test_any_generation_command_line_is_valid_or_a_one_line_error(argv, capsys, tmp_path):
    if "--renderer" in argv and argv[argv.index("--renderer") + 1] in ("egl", "auto"):
        argv[argv.index("--renderer") + 1] = "tiny"  # no GPU probing in a property test
    try:
        code = gen_main([*argv, "--out", str(tmp_path / "s"), "--dry-run"])
    except SystemExit as exc:  # argparse: a bad choice or a non-integer
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        *usage, last = err.strip().splitlines()
        assert last.startswith("p2p-gen: error:"), err
        assert not usage or usage[0].startswith("usage: p2p-gen"), err  # argparse's usage
    else:
        cfg = from_dict(GenConfig, json.loads(out[out.index("{"):]))  # validates again
        assert cfg.n >= 1 and cfg.views >= 1 and cfg.width >= 1 and cfg.height >= 1
    assert not (tmp_path / "s").exists()  # a dry run writes nothing
