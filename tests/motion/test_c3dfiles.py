"""C3D files as tables (exo_pin.motion.c3dfiles): frame counts checked against the data before ezc3d reads them,
and what is not a regular file, or is too large, refused before it is opened (Storage files too)."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ResourceError, TrajectoryFileError
from exo_pin.motion.c3dfiles import c3d_table
from exo_pin.motion.gaitlab import read_c3d, read_storage

from .test_gaitlab import angles_deg, opensim_columns, write_c3d, write_storage


def test_a_c3d_table_unprefixes_labels_and_refuses_two_subjects(tmp_path):
    import ezc3d

    path, t, _ = write_c3d(tmp_path / "p.c3d", prefix="Pat:")
    table = c3d_table(path)
    assert table.columns[:3] == ["RHipAngles.X", "RHipAngles.Y", "RHipAngles.Z"] and "LASI.Z" in table.columns
    np.testing.assert_allclose(table.read("RKneeAngles.X"), angles_deg(t)["knee_flexion"], atol=1e-4)  # float32 file
    assert list(table.rows[:2]) == [1, 2] and table.row_word == "frame"
    c = ezc3d.c3d(str(path))
    c["parameters"]["POINT"]["LABELS"]["value"] = ("Pat:RHipAngles", "Sam:RHipAngles", "Pat:RAnkleAngles", "LASI")
    c.write(str(tmp_path / "two.c3d"))
    with pytest.raises(TrajectoryFileError, match=r"points 'Pat:RHipAngles' and 'Sam:RHipAngles' are both RHipAngles"):
        c3d_table(tmp_path / "two.c3d")


def test_a_file_ezc3d_cannot_read_is_refused(tmp_path):
    path = tmp_path / "junk.c3d"
    path.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(TrajectoryFileError, match="not a C3D file ezc3d can read"):
        read_c3d(path)
    whole, _, _ = write_c3d(tmp_path / "whole.c3d")
    path.write_bytes(whole.read_bytes()[:3000])  # ezc3d reads the frames that are there: 22 of 101
    with pytest.raises(TrajectoryFileError, match="truncated: its header and POINT:FRAMES say 101 frames, the file holds 22"):
        read_c3d(path)


def patch_c3d(path, out, point_frames=None, last_frame=None):
    """``path``'s bytes with POINT:FRAMES and/or the header's last-frame word replaced (as a writer that got them
    wrong leaves them), written to ``out``."""
    import struct

    raw = bytearray(path.read_bytes())
    if point_frames is not None:
        at = raw.find(b"FRAMES", (raw[0] - 1) * 512)  # the POINT group's FRAMES (no other group has one here)
        assert raw[at - 2] in (6, 256 - 6) and raw[at + 8] == 2  # its name's length, then an int16 parameter
        raw[at + 10:at + 12] = struct.pack("<h", point_frames)
    if last_frame is not None:
        raw[8:10] = struct.pack("<H", last_frame)
    out.write_bytes(bytes(raw))
    return out


def test_c3d_frame_counts_that_the_data_does_not_hold_are_refused_naming_both(tmp_path):
    import ezc3d

    from exo_pin.motion.c3dfiles import c3d_layout

    path, _, _ = write_c3d(tmp_path / "w.c3d")
    layout = c3d_layout(path)
    assert layout["header_frames"] == layout["point_frames"] == 101 and layout["held"] >= 101
    # POINT:FRAMES past the data: ezc3d pads with the zeros of the last block (the hip would drop to 0 deg)
    both = patch_c3d(path, tmp_path / "both.c3d", point_frames=150, last_frame=150)
    padded = ezc3d.c3d(str(both))["data"]["points"]
    assert padded.shape[2] > 101 and np.all(padded[:3, :, -1] == 0)  # the defect this check prevents
    with pytest.raises(TrajectoryFileError, match=rf"truncated: its header and POINT:FRAMES say 150 frames, the file "
                                                  rf"holds {padded.shape[2]}") as err:
        read_c3d(both)
    assert err.value.column == "POINT:FRAMES"
    # POINT:FRAMES against the header's frames, either way
    for frames in (150, 60):
        with pytest.raises(TrajectoryFileError, match=rf"POINT:FRAMES says {frames} frames, its header 101 \(frames "
                                                      rf"1-101\); the file holds data for \d+"):
            read_c3d(patch_c3d(path, tmp_path / f"p{frames}.c3d", point_frames=frames))
    np.testing.assert_allclose(read_c3d(path).t[-1], 1.0)  # the file itself is fine


@pytest.mark.parametrize("reader", [read_storage, read_c3d])
def test_a_device_or_a_folder_is_refused_before_it_is_opened(tmp_path, reader):
    suffix = ".mot" if reader is read_storage else ".c3d"
    dev = tmp_path / f"zero{suffix}"
    dev.symlink_to("/dev/zero")  # read, it never ends
    with pytest.raises(TrajectoryFileError, match=rf"^--trajectory: {dev} is a device; give a regular file$") as err:
        reader(dev, option="--trajectory")
    assert err.value.file == str(dev)
    folder = tmp_path / f"dir{suffix}"
    folder.mkdir()
    with pytest.raises(TrajectoryFileError, match=r"is a folder; give a regular file"):
        reader(folder)
    with pytest.raises(TrajectoryFileError, match=r"none.* cannot read: no such file"):
        reader(tmp_path / f"none{suffix}")


def test_a_file_past_its_kinds_cap_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from exo_pin.motion import c3dfiles, labfiles

    path = write_storage(tmp_path / "walk.mot", opensim_columns("gait2392"))
    monkeypatch.setattr(labfiles, "STORAGE_MAX_BYTES", path.stat().st_size - 1)
    with pytest.raises(TrajectoryFileError, match=r"walk.mot is 0.0 MiB, larger than the 0 MiB any such file needs"):
        read_storage(path)
    c3d, _, _ = write_c3d(tmp_path / "w.c3d")
    monkeypatch.setattr(c3dfiles, "C3D_MAX_BYTES", c3d.stat().st_size - 1)
    with pytest.raises(TrajectoryFileError, match=r"w.c3d is 0.0 MiB, larger than"):
        read_c3d(c3d)


def test_a_c3d_whose_reading_cannot_fit_the_memory_is_refused_before_ezc3d_opens_it(tmp_path, monkeypatch):
    import ezc3d

    from exo_pin.motion import c3dfiles

    path, _, _ = write_c3d(tmp_path / "w.c3d")
    opened = []
    monkeypatch.setattr(ezc3d, "c3d", lambda *a, **k: opened.append(a))
    monkeypatch.setattr(c3dfiles, "EZC3D_BYTES_PER_BYTE", 2.0 ** 70)
    with pytest.raises(ResourceError, match=rf"^--trajectory {path} \(0 MiB of C3D, read whole by ezc3d\) needs more "
                                            r"memory than any machine has"):
        read_c3d(path, option="--trajectory")
    assert not opened
