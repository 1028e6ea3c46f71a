"""Package-level promises: a light import, the public names, the fakes and the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import zonda
from zonda import cli
from zonda.protocols import (
    FloorReasoner,
    ImageTextEmbedder,
    ObjectDetector,
    RoomPrior,
    TargetVerifier,
)
from zonda.testing import (
    FakeDetector,
    FakeEmbedder,
    FakeFloorReasoner,
    FakeRoomPrior,
    FakeVerifier,
)

HEAVY = ("sklearn", "networkx", "filterpy", "matplotlib", "httpx", "torch", "transformers")


def test_import_zonda_pulls_in_no_heavy_dependency():
    code = f"import sys, json, zonda; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


def test_public_names_exist():
    for name in zonda.__all__:
        assert hasattr(zonda, name), name
    assert issubclass(zonda.InvalidInputError, ValueError)
    assert issubclass(zonda.NoPathError, zonda.PlanningError)
    assert issubclass(zonda.NoFrontierError, zonda.PlanningError)
    assert issubclass(zonda.ModelCallError, zonda.ZondaError)
    assert not issubclass(zonda.ModelCallError, ValueError)


def _frame():
    k = zonda.CameraIntrinsics(10.0, 10.0, 2.0, 2.0, 4, 4)
    return zonda.Observation(np.ones((4, 4)), k, np.eye(4), np.eye(4), 0.0)


def test_fakes_implement_the_protocols():
    assert isinstance(FakeDetector(), ObjectDetector)
    assert isinstance(FakeEmbedder(), ImageTextEmbedder)
    assert isinstance(FakeRoomPrior(), RoomPrior)
    assert isinstance(FakeVerifier(), TargetVerifier)
    assert isinstance(FakeFloorReasoner(), FloorReasoner)
    assert not isinstance(object(), ObjectDetector)


def test_fakes_behave_as_documented():
    frame = _frame()
    dets = zonda.Detections(["tv", "radio"], [0.9, 0.6], [[0, 0, 1, 1], [1, 1, 2, 2]])
    det = FakeDetector(dets)
    assert det.detect(frame, ["radio"]).labels == ("radio",) and det.calls == 1
    assert len(FakeDetector().detect(frame, ["tv"])) == 0
    with pytest.raises(TimeoutError):
        FakeDetector(raise_on_call=TimeoutError("slow")).detect(frame, ["tv"])
    emb = FakeEmbedder(dim=8)
    texts = emb.embed_texts(["tv", "bedroom", "tv"])
    np.testing.assert_allclose(np.linalg.norm(texts, axis=1), 1.0)
    np.testing.assert_array_equal(texts[0], texts[2])
    assert emb.embed_texts([]).shape == (0, 8)
    np.testing.assert_array_equal(
        emb.embed_image(np.zeros((2, 2, 3), np.uint8)), emb.embed_texts(["image"])[0]
    )
    assert FakeRoomPrior({"bed": "bedroom"}).likely_room("bed") == "bedroom"
    assert FakeRoomPrior().likely_room("sofa") == "living room"
    ver = FakeVerifier([zonda.Verdict(False, 0.2), zonda.Verdict(True, 0.9)])
    assert [ver.verify("tv", []).accepted for _ in range(3)] == [False, True, True]
    assert len(ver.seen) == 3
    fr = FakeFloorReasoner(["landing", "new_floor"])
    assert [fr.classify([frame]) for _ in range(3)] == ["landing", "new_floor", "new_floor"]
    with pytest.raises(RuntimeError):
        FakeFloorReasoner(raise_on_call=RuntimeError("down")).classify([frame])


def test_cli_config_prints_a_loadable_configuration(tmp_path, capsys):
    assert cli.main(["config"]) == 0
    toml_text = capsys.readouterr().out
    (tmp_path / "c.toml").write_text(toml_text)
    assert zonda.ZondaConfig.from_file(tmp_path / "c.toml") == zonda.ZondaConfig()
    assert cli.main(["config", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["tracking"]["gate_m"] == 1.0


def test_cli_reports_errors_and_usage(tmp_path, capsys):
    bad = tmp_path / "c.json"
    bad.write_text(json.dumps({"tracking": {"gate_m": -2}}))
    assert cli.main(["config", "--from", str(bad)]) == 2
    assert "tracking.gate_m" in capsys.readouterr().err
    assert cli.main([]) == 2
    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert "zonda 0.1.0" in capsys.readouterr().out


def test_console_script_is_installed():
    out = subprocess.run(
        [sys.executable, "-m", "zonda.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == f"zonda {zonda.__version__}"
