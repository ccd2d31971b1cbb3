"""The README's "From Python" examples run as written (a model file of one's own in
place of models/my_motor.toml, a LocalCluster in place of a remote scheduler)."""

import re

import pytest

from conftest import FIG2, ROOT

distributed = pytest.importorskip("distributed")


def readme_blocks():
    text = (ROOT / "README.md").read_text()
    section = text.split("## From Python", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_readme_python_examples_run(tmp_path, monkeypatch):
    blocks = readme_blocks()
    assert len(blocks) == 2
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "my_motor.toml").write_text(FIG2.replace("fig2_file", "my_motor"))
    monkeypatch.chdir(tmp_path)
    remote = 'Client("tcp://scheduler:8786")'
    assert remote in blocks[1]
    local = (
        'Client(distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", '
        'dashboard_address=None, silence_logs=40))'
    )
    namespace = {"distributed": distributed}
    exec(compile(blocks[0], "README.md (From Python, 1)", "exec"), namespace)
    exec(compile(blocks[1].replace(remote, local), "README.md (From Python, 2)", "exec"), namespace)
    assert (tmp_path / "my_motor.equations.json").exists()
    assert len(namespace["table"]) == 10_000
    assert (namespace["table"]["status"] == "ok").all()
    client = distributed.default_client()
    cluster = client.cluster
    client.close()
    cluster.close()
