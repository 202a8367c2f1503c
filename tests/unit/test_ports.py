"""PX4's SITL port map (simlink/ports.py): the numbers, the bound, and no collision anywhere in it."""

from __future__ import annotations

import pytest

from simlink import ports


def test_px4_map_numbers():
    e = ports.endpoints(7)
    assert (e.sim_port, e.gcs_local, e.gcs_remote, e.api_local, e.api_remote, e.sysid) == (
        4567, 18577, 14550, 14587, 14547, 8)
    e = ports.endpoints(10)  # PX4: 14540 + 10 would be 14550, so instances ≥ 10 share 14549
    assert (e.api_remote, e.api_local, e.gcs_remote) == (14549, 14590, 14550)
    last = ports.endpoints(ports.MAX_INSTANCE)
    assert last.sysid == 250 and last.api_remote == 14549


def test_no_collision_for_every_allowed_instance():
    """No port an instance binds is bound by another instance or is a remote anyone sends to
    (the old map's 14550 + N was instance N + 10's API port and N − 30's 14580 + N − 30)."""
    eps = [ports.endpoints(n) for n in range(ports.MAX_INSTANCE + 1)]
    bound: dict[int, int] = {}
    for e in eps:
        assert len(set(e.bound_ports())) == 3
        for p in e.bound_ports():
            assert p not in bound, f"port {p}: instances {bound.get(p)} and {e.instance}"
            bound[p] = e.instance
    remotes = {e.gcs_remote for e in eps} | {e.api_remote for e in eps}
    assert remotes == {14550, *range(14540, 14550)}
    assert not remotes & set(bound)
    assert ports.all_bound_ports() == frozenset(bound)
    assert len({e.sysid for e in eps}) == len(eps)


@pytest.mark.parametrize("bad", [-1, ports.MAX_INSTANCE + 1, 1.5, True, "3"])
def test_instance_beyond_the_map_is_refused(bad):
    with pytest.raises(ValueError, match=r"--instance must be an integer in \[0, 249\]"):
        ports.endpoints(bad)


def test_gcs_port_override():
    assert ports.endpoints(3, gcs_port=24553).gcs_remote == 24553
    for bad in (14545, 18570, 14583, 4600, 0, 70000):
        with pytest.raises(ValueError, match="--gcs-port"):
            ports.endpoints(0, gcs_port=bad)


def test_api_port_override():
    """--api-port: the API link's remote of its own (PX4 sends instances ≥ 10 all to 14549)."""
    assert ports.endpoints(12).api_remote == 14549
    ep = ports.endpoints(12, api_port=34552)
    assert ep.api_remote == 34552 and ep.api_local == 14592 and ep.gcs_remote == 14550
    for bad in (14545, 14550, 18570, 14583, 4600, 0, 70000):
        with pytest.raises(ValueError, match="--api-port"):
            ports.endpoints(0, api_port=bad)
