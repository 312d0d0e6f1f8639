"""frw's logs as Foxglove reads them: the 3-D view in Foxglove's official schemas (checked
against Foxglove's published packages, not frw's code), the shipped layout's message paths
present in real logs, and `frw diagnose --log`."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

MODEL = "configs/paper_nonlinear.toml"
TOPICS_3D = {"/tf": "FrameTransforms", "/scene": "SceneUpdate", "/track": "SceneUpdate"}
MODELS = ["/measured", "/nominal", "/recalibrated", "/corrected", "/residual"]


def _run(frw_bin: Path, *args: str) -> dict[str, Any]:
    out = subprocess.run([str(frw_bin), *args, "--json"], check=True, capture_output=True, text=True)
    result: dict[str, Any] = json.loads(out.stdout)
    return result


@pytest.fixture(scope="module")
def run_logs(tmp_path_factory: pytest.TempPathFactory, frw_bin: Path, root: Path) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("logs")
    logs = {}
    for enc in ["protobuf", "json"]:
        logs[enc] = out / enc / "run.mcap"
        logs[enc].parent.mkdir()
        v = _run(frw_bin, "run", str(root / "configs" / "m113_frw.toml"), "-o", str(logs[enc]), "--encoding", enc)
        assert v["outputs"]["layout"] == str(logs[enc].parent / "foxglove_layout.json")
    return logs


@pytest.fixture(scope="module")
def diagnosis_log(tmp_path_factory: pytest.TempPathFactory, frw_bin: Path, root: Path) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("diag")
    subprocess.run(
        [str(frw_bin), "twin", "--model", str(root / MODEL), "--out", str(out), "--effects", "bump_stop",
         "--duration", "30", "--seed", "5"],
        check=True, capture_output=True,
    )
    log = out / "diag.mcap"
    v = _run(frw_bin, "diagnose", "--model", str(root / MODEL), "--fit", str(out / "runs" / "case_000_fit.csv"),
             "--holdout", str(out / "runs" / "case_000_holdout.csv"), "--only", "bump_stop",
             "--corrected", str(out / "corrected.toml"), "--log", str(log))
    return log, v


def _messages(path: Path, decode: bool) -> Iterator[tuple[Any, Any, Any, Any]]:
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        if decode:
            yield from reader.iter_decoded_messages()
        else:
            for schema, channel, message in reader.iter_messages():
                yield schema, channel, message, None


def _fields(desc: Any) -> list[tuple[str, int, int, int, str]]:
    """A message descriptor's fields as (name, number, type, label, type name), recursively."""
    proto = descriptor_pb2.DescriptorProto()
    desc.CopyToProto(proto)
    out: list[tuple[str, int, int, int, str]] = []
    for f, fd in zip(proto.field, desc.fields, strict=True):
        out.append((f.name, f.number, int(f.type), int(f.label), f.type_name.lstrip(".")))
        if fd.message_type is not None and fd.message_type.full_name != desc.full_name:
            for n, number, kind, label, type_name in _fields(fd.message_type):
                out.append((f"{f.name}.{n}", number, kind, label, type_name))
    return out


def test_the_3d_view_carries_foxglove_s_published_protobuf_schemas(run_logs: dict[str, Path]) -> None:
    from google.protobuf import descriptor_pool

    import foxglove_schemas_protobuf.FrameTransforms_pb2 as ft
    import foxglove_schemas_protobuf.SceneUpdate_pb2 as su

    published = {"FrameTransforms": ft.DESCRIPTOR.message_types_by_name["FrameTransforms"],
                 "SceneUpdate": su.DESCRIPTOR.message_types_by_name["SceneUpdate"]}
    seen: dict[str, int] = {}
    spins = []
    for schema, channel, message, proto in _messages(run_logs["protobuf"], decode=True):
        if channel.topic not in TOPICS_3D:
            continue
        name = TOPICS_3D[channel.topic]
        assert schema.name == f"foxglove.{name}" and schema.encoding == "protobuf"
        if channel.topic not in seen:
            fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            pool = descriptor_pool.DescriptorPool()
            for fd in fds.file:
                pool.Add(fd)
            ours = pool.FindMessageTypeByName(f"foxglove.{name}")
            assert _fields(ours) == _fields(published[name]), channel.topic
        seen[channel.topic] = seen.get(channel.topic, 0) + 1
        assert message.sequence == seen[channel.topic]  # sequence numbers count per channel
        if channel.topic == "/tf":
            frames = {t.child_frame_id: t for t in proto.transforms}
            assert set(frames) == {"hull", *(f"wheel_{i}" for i in range(1, 6))}
            spins.append(frames["wheel_1"].rotation.y)
    assert set(seen) == set(TOPICS_3D)
    assert len({round(s, 6) for s in spins}) > 10, "the wheels do not spin"


def test_json_logs_validate_against_foxglove_s_json_schemas(run_logs: dict[str, Path], root: Path) -> None:
    schemas = {name: json.loads((root / "crates" / "frw-io" / "schemas" / "foxglove" / f"{name}.json").read_text())
               for name in ["FrameTransforms", "SceneUpdate"]}
    checked: dict[str, int] = {}
    for schema, channel, message, _ in _messages(run_logs["json"], decode=False):
        assert schema.encoding == "jsonschema"
        if channel.topic in TOPICS_3D:
            assert json.loads(schema.data) == schemas[TOPICS_3D[channel.topic]]
        if checked.get(channel.topic, 0) < 20:
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            checked[channel.topic] = checked.get(channel.topic, 0) + 1
    assert set(TOPICS_3D) <= set(checked)


def _layout_paths(layout: dict[str, Any], tab: str) -> tuple[set[str], dict[str, Any]]:
    """The message paths of one tab's panels, and the 3-D panels' configs."""
    tabs = next(v for k, v in layout["configById"].items() if k.startswith("Tab!"))["tabs"]
    node = next(t["layout"] for t in tabs if t["title"].startswith(tab))
    ids: list[str] = []

    def walk(n: Any) -> None:
        if isinstance(n, str):
            ids.append(n)
        else:
            walk(n["first"])
            walk(n["second"])

    walk(node)
    paths: set[str] = set()
    threed: dict[str, Any] = {}
    for i in ids:
        cfg = layout["configById"][i]
        paths.update(p["value"] for p in cfg.get("paths", []))
        if "topicPath" in cfg:
            paths.add(cfg["topicPath"])
        if i.startswith("3D!"):
            threed[i] = cfg
    return paths, threed


def _present(path: Path) -> tuple[set[str], set[str]]:
    """Every `/topic.field` (and `/topic`) in a log, and its frames."""
    have: set[str] = set()
    frames: set[str] = set()
    for _, channel, _, proto in _messages(path, decode=True):
        have.add(channel.topic)
        for f in proto.DESCRIPTOR.fields:
            have.add(f"{channel.topic}.{f.name}")
        if channel.topic == "/tf":
            frames.update(t.child_frame_id for t in proto.transforms)
    return have, frames


def test_every_message_path_of_the_shipped_layout_is_in_a_log(
    run_logs: dict[str, Path], diagnosis_log: tuple[Path, dict[str, Any]], root: Path
) -> None:
    layout = json.loads((root / "configs" / "foxglove_layout.json").read_text())
    # frw run writes the shipped layout beside the log
    assert json.loads((run_logs["protobuf"].parent / "foxglove_layout.json").read_text()) == layout
    ride, threed = _layout_paths(layout, "Ride")
    have, frames = _present(run_logs["protobuf"])
    assert ride and ride <= have, sorted(ride - have)
    for cfg in threed.values():
        assert cfg["followTf"] in frames
        assert set(cfg["topics"]) <= have
    diag, _ = _layout_paths(layout, "Diagnosis")
    have, _ = _present(diagnosis_log[0])
    assert diag and diag <= have, sorted(diag - have)


def test_the_layout_is_what_its_script_writes(root: Path) -> None:
    out = subprocess.run(["python3", str(root / "scripts" / "foxglove_layout.py")], check=True,
                         capture_output=True, text=True).stdout
    assert json.loads(out) == json.loads((root / "configs" / "foxglove_layout.json").read_text())


def test_a_diagnosis_log_holds_the_held_out_run_and_the_three_models(diagnosis_log: tuple[Path, dict[str, Any]]) -> None:
    log, v = diagnosis_log
    assert v["log"] == str(log)
    rows: dict[str, list[Any]] = {}
    for schema, channel, _, proto in _messages(log, decode=True):
        assert schema.name == "frw.Traces"
        rows.setdefault(channel.topic, []).append(proto)
    assert list(rows) == MODELS
    n = {len(r) for r in rows.values()}
    assert len(n) == 1 and n.pop() > 1000
    t0, t1 = v["windows"][1]
    assert abs(rows["/measured"][0].t - t0) < 0.01 and rows["/measured"][-1].t < t1
    # the residual is measured − corrected, and the corrected model is closer than the nominal one
    channels = [f.name for f in rows["/measured"][0].DESCRIPTOR.fields][1:]
    assert "body_acc" in channels
    for ch in channels:
        for m, c, r in zip(rows["/measured"][::50], rows["/corrected"][::50], rows["/residual"][::50], strict=True):
            assert abs(getattr(r, ch) - (getattr(m, ch) - getattr(c, ch))) <= 1e-5 * max(1.0, abs(getattr(m, ch)))

    def sq(topic: str, ch: str) -> float:
        return float(sum((getattr(m, ch) - getattr(p, ch)) ** 2 for m, p in zip(rows["/measured"], rows[topic], strict=True)))

    assert sum(sq("/corrected", ch) for ch in channels) < sum(sq("/nominal", ch) for ch in channels)
    with open(log, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f, validate_crcs=True).iter_metadata()}
    assert meta["diagnosis"]["verdict"] == v["verdict"]["kind"]
    assert meta["diagnosis"]["effects"] == ",".join(v["verdict"]["effects"])
    assert {p["key"] for p in v["params"]} <= set(meta["fitted_params"])
