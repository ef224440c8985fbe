"""jaxvo.atomic: concurrent writers of one file, and a failed write that keeps the old file."""

import threading

import pytest

from jaxvo.atomic import write_atomic


def test_concurrent_writers_of_one_file_all_succeed(tmp_path):
    path = tmp_path / "config.json"
    errors = []

    def writer(i):
        try:
            for _ in range(50):
                write_atomic(path, f"writer {i}\n" * 100)
        except Exception as e:  # noqa: BLE001 - collected and asserted below
            errors.append(e)

    threads = [threading.Thread(target=writer, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    text = path.read_text()
    assert text in {f"writer {i}\n" * 100 for i in range(4)}  # one whole write, never a mix
    assert [p.name for p in tmp_path.iterdir()] == ["config.json"]  # no temporary files left


def test_a_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "model.npz"
    write_atomic(path, b"old")
    with pytest.raises(TypeError):
        write_atomic(path, 12345)  # not bytes or str
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.npz"]
