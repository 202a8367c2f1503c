"""`coax-gcs`'s defaults from `--instance` (PX4's port map) and its help text."""

from __future__ import annotations

import pytest

from gcs_tools.cli import _resolve as resolve
from gcs_tools.cli import build_parser, main
from gcs_tools.lossy_relay import relay_from_args


def _args(*argv: str):
    a = build_parser().parse_args([*argv])
    resolve(a)
    return a


def test_instance_n_is_reached_on_its_api_link_without_binding_a_port():
    a = _args("--instance", "30", "status")
    # 14580 + 30 is the API link's own port: nothing to bind, so a QGroundControl on 14550 and
    # instance 0 (which binds 14580) do not stop it (the old udpin:0.0.0.0:14580 did)
    assert a.connect == "udpout:127.0.0.1:14610" and a.sysid == 31 and a.sim == "127.0.0.1:4590"
    assert _args("status", "--sysid", "3").connect == "udpout:127.0.0.1:14580"


def test_instance_beyond_the_map_is_one_line(capsys):
    assert main(["--instance", "250", "status"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["coax-gcs: error: --instance must be an integer in [0, 249] (system ids "
                   "1..250, PX4's port map), got 250"]


def test_relay_targets_the_instances_gcs_link():
    r = relay_from_args(_args("--instance", "3", "relay", "--listen", "127.0.0.1:0"))
    try:
        assert r.target == ("127.0.0.1", 18573)
    finally:
        r.close()


def test_help_description_is_a_whole_sentence():
    p = build_parser()
    assert p.description.endswith(".") and "\n" not in p.description
    assert "Defaults:" in p.epilog


@pytest.mark.parametrize("argv", [["takeoff", "x"], ["nosuch"], ["--instance", "x", "status"]])
def test_usage_error_is_one_line(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coax-gcs") and ": error: " in err[0], err
