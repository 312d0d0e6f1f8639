"""Writes frw's Foxglove layout (configs/foxglove_layout.json) to stdout.

    python3 scripts/foxglove_layout.py > configs/foxglove_layout.json

Foxglove's layout format (`configById` panels and a `layout` tree, as in the layouts of
foxglove-sdk's examples). Tab "Ride (frw run)": Plot panels of BA, AA, BD and PA, the five
suspension deflections and the five dynamic wheel loads (the paper's Figs. 7-12), a 3D
panel following the `hull` frame and a Raw Messages panel on `/state`. Tab "Diagnosis
(frw diagnose --log)": measured against the nominal, recalibrated and corrected models
for body_acc, pitch_rate, defl_1 and wheel_acc_1, and the residuals.
tests/python/test_foxglove.py checks that the committed file is this script's output and
that every message path in it exists in a log.
"""
import json
COLORS = ["#4e98e2", "#f5774d", "#f7df71", "#5cd6a9", "#a395e0", "#e05d9a"]
def plot(title, paths, names=None):
    series = []
    for k, p in enumerate(paths):
        s = {"value": p, "enabled": True, "color": COLORS[k % len(COLORS)], "timestampMethod": "receiveTime"}
        if names:
            s["label"] = names[k]
        series.append(s)
    return {"paths": series, "foxglovePanelTitle": title, "showXAxisLabels": True, "showYAxisLabels": True,
            "showLegend": True, "legendDisplay": "floating", "isSynced": True, "xAxisVal": "timestamp"}
cfg = {}
def panel(kind, ident, conf):
    key = f"{kind}!{ident}"
    cfg[key] = conf
    return key
ba = panel("Plot", "frwba", plot("BA body acceleration (m/s²)", ["/state.body_acc"]))
aa = panel("Plot", "frwaa", plot("AA pitch acceleration (rad/s²)", ["/state.pitch_acc"]))
bd = panel("Plot", "frwbd", plot("BD bounce (m)", ["/state.body_z"]))
pa = panel("Plot", "frwpa", plot("PA pitch (rad)", ["/state.pitch"]))
defl = panel("Plot", "frwdefl", plot("Suspension deflections (m)", [f"/state.defl_{i}" for i in range(1, 6)]))
dyn = panel("Plot", "frwdyn", plot("Dynamic wheel loads (N)", [f"/state.dyn_load_{i}" for i in range(1, 6)]))
three = panel("3D", "frw3d", {
    "cameraState": {"distance": 12, "perspective": True, "phi": 70, "thetaOffset": 30,
                    "target": [0, 0, 0], "targetOffset": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
                    "fovy": 45, "near": 0.1, "far": 5000},
    "followMode": "follow-position", "followTf": "hull",
    "scene": {"enableStats": False, "transforms": {"showLabel": False, "visible": False}},
    "transforms": {}, "topics": {"/scene": {"visible": True}, "/track": {"visible": True}},
    "layers": {"grid": {"visible": True, "frameLocked": True, "label": "Grid", "instanceId": "frwgrid",
                        "layerId": "foxglove.Grid", "size": 20, "divisions": 20, "lineWidth": 1,
                        "color": "#248eff", "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1}},
    "publish": {"type": "point"}, "imageMode": {}})
raw = panel("RawMessages", "frwraw", {"topicPath": "/state", "diffEnabled": False, "diffMethod": "custom",
                                     "diffTopicPath": "", "showFullMessageForDiff": False})
ride = {"direction": "row", "splitPercentage": 55,
        "first": {"direction": "column",
                  "first": {"direction": "row", "first": ba, "second": aa},
                  "second": {"direction": "column",
                             "first": {"direction": "row", "first": bd, "second": pa},
                             "second": {"direction": "column", "first": defl, "second": dyn}},
                  "splitPercentage": 33},
        "second": {"direction": "column", "first": three, "second": raw, "splitPercentage": 65}}
DIAG = ["body_acc", "pitch_rate", "defl_1", "wheel_acc_1"]
models = ["/measured", "/nominal", "/recalibrated", "/corrected"]
dpanels = []
for ch in DIAG:
    dpanels.append(panel("Plot", f"frwdiag{ch.replace('_', '')}",
                         plot(f"{ch}: measured and the three models", [f"{m}.{ch}" for m in models],
                              ["measured", "nominal", "recalibrated", "corrected"])))
resid = panel("Plot", "frwresid", plot("Residual, measured − corrected", [f"/residual.{ch}" for ch in DIAG]))
diag = {"direction": "column",
        "first": {"direction": "row", "first": dpanels[0], "second": dpanels[1]},
        "second": {"direction": "column",
                   "first": {"direction": "row", "first": dpanels[2], "second": dpanels[3]},
                   "second": resid, "splitPercentage": 60},
        "splitPercentage": 40}
tab = panel("Tab", "frwtabs", {"activeTabIdx": 0, "tabs": [{"title": "Ride (frw run)", "layout": ride},
                                                           {"title": "Diagnosis (frw diagnose --log)", "layout": diag}]})
layout = {"configById": cfg, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1}, "layout": tab}
print(json.dumps(layout, indent=2, ensure_ascii=False))
