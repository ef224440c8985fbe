"""train.logging.Progress: a resumed run's metrics log holds each step once."""

import json

from jaxvo.train.logging import METRICS_FILE, Progress


def _steps(run_dir):
    return [json.loads(line)["step"] for line in (run_dir / METRICS_FILE).read_text().splitlines()]


def test_resuming_drops_the_rows_past_the_checkpoint_and_a_cut_line(tmp_path):
    with Progress(tmp_path, start=0, total=10, show=False) as p:
        for step in range(1, 8):
            p.log(step, {"loss": 1.0 / step})
    with open(tmp_path / METRICS_FILE, "a") as f:
        f.write('{"step": 8, "lo')  # the process died mid-line
    # The last checkpoint was step 5: the resumed process redoes 6, 7, ...
    with Progress(tmp_path, start=5, total=10, show=False) as p:
        for step in range(6, 11):
            p.log(step, {"loss": 1.0 / step})
    assert _steps(tmp_path) == list(range(1, 11))


def test_a_log_without_rows_past_the_start_is_left_as_it_is(tmp_path):
    with Progress(tmp_path, start=0, total=3, show=False) as p:
        p.log(1, {"loss": 1.0})
    before = (tmp_path / METRICS_FILE).stat().st_mtime_ns
    Progress(tmp_path, start=1, total=3, show=False).close()
    assert (tmp_path / METRICS_FILE).stat().st_mtime_ns == before and _steps(tmp_path) == [1]
