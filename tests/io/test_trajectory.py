"""TUM trajectories and Freiburg relation files."""

import os

import numpy as np
import pytest

from depthnav.core.errors import InputError
from depthnav.io.trajectory import Trajectory, read_relations, read_tum, write_tum


def test_tum_round_trip(tmp_path):
    poses = np.array([[0.0, 0.0, 0.0], [1.5, -2.25, np.pi / 2], [3.0, 1.0, -3.0]])
    traj = Trajectory.from_poses_2d([10.0, 10.5, 11.000000001], poses)
    out = tmp_path / "t.tum"
    write_tum(out, traj)
    back = read_tum(out)
    np.testing.assert_allclose(back.stamps_s, [10.0, 10.5, 11.000000001], atol=1e-9)
    np.testing.assert_allclose(back.poses_2d(), poses, atol=1e-6)
    # the second line as TUM writes it: yaw 90 deg = quaternion (0, 0, sin 45, cos 45)
    line = out.read_text().splitlines()[2].split()
    assert line[:4] == ["10.500000000", "1.500000", "-2.250000", "0.000000"]
    assert float(line[6]) == pytest.approx(np.sqrt(0.5), abs=1e-9)


def test_tum_reads_comments_and_normalises(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("# header\n1.0 1 2 3 0 0 0 2\n\n2.0 1 2 3 0 0 2 0  # half turn\n")
    t = read_tum(f)
    np.testing.assert_allclose(t.quaternions_xyzw[0], [0, 0, 0, 1])
    assert t.poses_2d()[1, 2] == pytest.approx(np.pi)


@pytest.mark.parametrize("text, match", [
    ("1 2 3\n", "8 numbers"),
    ("1 2 3 4 5 6 7 x\n", "not a number"),
    ("1 2 3 4 0 0 0 0\n", "zero quaternion"),
    ("1 2 3 4 0 0 nan 1\n", "NaN"),
    ("# only a comment\n", "no TUM"),
])
def test_tum_bad_lines(tmp_path, text, match):
    f = tmp_path / "bad.tum"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_tum(f)


def test_tum_garbage_and_fifo(tmp_path):
    g = tmp_path / "g.tum"
    g.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not a text file"):
        read_tum(g)
    fifo = tmp_path / "f.tum"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="FIFO"):
        read_tum(fifo)
    with pytest.raises(InputError, match="does not exist"):
        read_tum(tmp_path / "missing.tum")


def test_relations_shared_aces(shared_data):
    rel = read_relations(shared_data / "slam" / "freiburg" / "aces.relations")
    assert len(rel) == 1279  # MANIFEST
    # first line: 90.239599 90.719599 0.422330 -0.000750 0 0 0 0.017260
    assert rel.stamp1_s[0] == 90.239599 and rel.stamp2_s[0] == 90.719599
    np.testing.assert_allclose(rel.poses_2d()[0], [0.422330, -0.000750, 0.017260])
