"""The one aligned writev helper of the cache and the worker's hand-over."""
import os

import numpy as np
import pytest

from game.io import aligned_io


def test_aligned_rounds_up_to_the_alignment():
    assert [aligned_io.aligned(n) for n in (0, 1, 63, 64, 65)] == [0, 64, 64, 64, 128]


def test_lay_out_puts_every_buffer_on_an_aligned_offset_without_copying():
    buffers = [b"abc", np.arange(5, dtype=np.float32), b"", np.ones((3, 3))]
    pieces, offsets, length = aligned_io.lay_out(buffers)
    assert offsets == [0, 64, 128, 128]
    assert length == 128 + 72
    assert all(offset % aligned_io.ALIGN == 0 for offset in offsets)
    assert buffers[1] in [p for p in pieces if isinstance(p, np.ndarray)]      # the array itself
    assert sum(memoryview(p).nbytes for p in pieces) == length


def test_write_all_writes_the_layout_in_batches(tmp_path):
    buffers = [np.full(3, k % 256, np.uint8) for k in range(1500)]      # 3000 pieces with the padding
    pieces, offsets, length = aligned_io.lay_out(buffers)
    assert len(pieces) > 2 * aligned_io._BATCH
    path = tmp_path / "laid-out"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        aligned_io.write_all(fd, pieces)
    finally:
        os.close(fd)
    data = np.fromfile(path, np.uint8)
    assert len(data) == length
    for k in (0, 1, 511, 512, 1499):
        assert data[offsets[k]:offsets[k] + 3].tolist() == [k % 256] * 3


def test_a_short_write_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "writev", lambda fd, pieces: 1)         # the disk took one byte
    fd = os.open(tmp_path / "short", os.O_WRONLY | os.O_CREAT)
    try:
        with pytest.raises(OSError, match="disk full?"):
            aligned_io.write_all(fd, [b"abc"], problem="disk full?")
    finally:
        os.close(fd)
