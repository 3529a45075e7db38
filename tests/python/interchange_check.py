"""Reads Kestrel's interchange files with the tools peers use.

    interchange_check.py geojson FILE   # RFC 7946 per geojson-pydantic (model and its JSON Schema),
                                        # and every position recomputed with PROJ from the local metres
    interchange_check.py data-yaml FILE # data.yaml resolved the way Ultralytics' check_det_dataset does
    interchange_check.py wpl FILE       # a QGC WPL 110 list loaded by pymavlink's mavwp
    interchange_check.py plan FILE      # a QGroundControl .plan read against its documented JSON format,
                                        # then imported by MAVSDK's QGroundControl plan importer
    interchange_check.py kml FILE       # a KML document parsed by fastkml

Prints one JSON line of what it found; exits non-zero with the reason on the first failure.
"""

import json
import sys
from pathlib import Path


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(1)


def check_geojson(path):
    import jsonschema
    from geojson_pydantic import FeatureCollection
    from pyproj import Transformer

    doc = json.loads(Path(path).read_text())
    FeatureCollection.model_validate(doc)  # raises with the offending member
    jsonschema.validate(doc, FeatureCollection.model_json_schema())
    origin = doc.get("origin")
    if not origin:
        fail("no origin foreign member")
    # Local east-north-up metres -> WGS84, by PROJ's own topocentric conversion.
    enu_to_geo = Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={origin['lat_deg']} +lon_0={origin['lon_deg']} +h_0={origin['alt_m']}"
    )
    kinds = {}
    worst = 0.0
    for f in doc["features"]:
        lon, lat, alt = f["geometry"]["coordinates"]
        if not (-180 <= lon <= 180 and -90 <= lat <= 90):
            fail(f"{f['id']}: position {lon}, {lat} is off the Earth (longitude first?)")
        p = f["properties"]
        want = enu_to_geo.transform(p["x_m"], p["y_m"], p["z_m"], direction="INVERSE")
        worst = max(worst, abs(want[0] - lon), abs(want[1] - lat), abs(want[2] - alt) * 1e-5)
        kinds[p["kind"]] = kinds.get(p["kind"], 0) + 1
    if worst > 1e-9:
        fail(f"a position differs from PROJ's by {worst} degrees")
    print(json.dumps({"features": len(doc["features"]), "kinds": kinds, "worst_deg": worst}))


def check_data_yaml(path):
    import yaml

    yaml_file = Path(path)
    data = yaml.safe_load(yaml_file.read_text())
    for key in ("train", "val", "names"):
        if key not in data:
            fail(f"data.yaml has no '{key}'")
    # Ultralytics: the root is `path`, else the YAML's folder; a relative root that does not
    # exist from the working directory is looked up under its datasets_dir setting instead
    # (which is why `path: .` failed outside the folder). A stand-in for that folder:
    root = Path(data.get("path") or yaml_file.parent)
    if not root.exists() and not root.is_absolute():
        root = (Path.cwd() / "datasets" / root).resolve()
    found = {}
    for key in ("train", "val", "test"):
        if data.get(key):
            split = (root / data[key]).resolve()
            if not split.exists():
                fail(f"{key}: {split} does not exist (resolved from {Path.cwd()})")
            found[key] = len([p for p in split.iterdir() if p.suffix in (".png", ".jpg")])
    names = data["names"]
    names = list(names.values()) if isinstance(names, dict) else names
    if data.get("nc", len(names)) != len(names):
        fail(f"nc {data['nc']} but {len(names)} names")
    print(json.dumps({"names": names, "images": found}))


def check_wpl(path):
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    n = loader.load(path)  # raises on a malformed line
    items = [loader.wp(i) for i in range(n)]
    commands = {}
    for w in items[1:]:
        commands[str(w.command)] = commands.get(str(w.command), 0) + 1
    waypoints = [[w.x, w.y, w.z] for w in items[1:] if w.command == 16]
    print(json.dumps({"count": n, "home": [items[0].x, items[0].y, items[0].z], "commands": commands, "waypoints": waypoints}))


def check_plan(path):
    # QGroundControl's documented .plan format (docs.qgroundcontrol.com, "Plan File Format"):
    # the members its loader requires, with their types.
    doc = json.loads(Path(path).read_text())
    if doc.get("fileType") != "Plan" or doc.get("version") != 1:
        fail(f"not a version 1 Plan file: {doc.get('fileType')} {doc.get('version')}")
    for key in ("groundStation", "mission", "geoFence", "rallyPoints"):
        if key not in doc:
            fail(f"no {key}")
    m = doc["mission"]
    if m.get("version") != 2:
        fail("mission version is not 2")
    for key, kind in (("firmwareType", int), ("vehicleType", int), ("cruiseSpeed", (int, float)), ("hoverSpeed", (int, float)), ("items", list), ("plannedHomePosition", list)):
        if not isinstance(m.get(key), kind):
            fail(f"mission.{key} missing or not {kind}")
    if len(m["plannedHomePosition"]) != 3:
        fail("plannedHomePosition is not [lat, lon, alt]")
    commands, waypoints = {}, []
    for k, item in enumerate(m["items"]):
        if item.get("type") != "SimpleItem":
            fail(f"items[{k}] is not a SimpleItem")
        for key, kind in (("autoContinue", bool), ("command", int), ("doJumpId", int), ("frame", int), ("params", list)):
            if not isinstance(item.get(key), kind):
                fail(f"items[{k}].{key} missing or not {kind}")
        if item["doJumpId"] != k + 1:
            fail(f"items[{k}].doJumpId is {item['doJumpId']}")
        if len(item["params"]) != 7 or not all(p is None or isinstance(p, (int, float)) for p in item["params"]):
            fail(f"items[{k}].params is not seven numbers or nulls")
        commands[str(item["command"])] = commands.get(str(item["command"]), 0) + 1
        if item["command"] == 16:
            waypoints.append(item["params"][4:7])
    imported = import_with_mavsdk(path)
    if imported["count"] != len(m["items"]) or imported["commands"] != commands:
        fail(f"MAVSDK imports {imported} from the plan, which lists {len(m['items'])} items {commands}")
    print(json.dumps({"count": len(m["items"]), "home": m["plannedHomePosition"], "commands": commands, "waypoints": waypoints, "mavsdk": imported}))


def import_with_mavsdk(path):
    """The mission items MAVSDK (the MAVLink project's SDK, its native binding) imports from a
    .plan. Its importer belongs to a vehicle, so a second MAVSDK instance plays the autopilot on
    loopback UDP; nothing is uploaded."""
    import socket

    from mavsdk.component_type import ComponentType
    from mavsdk.mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT)) as vehicle, Mavsdk(
        Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    ) as station:
        station.add_any_connection(f"udpin://127.0.0.1:{port}")
        vehicle.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = station.first_autopilot(20.0)
        if system is None:
            fail("MAVSDK saw no autopilot on loopback within 20 s")
        items = MissionRaw(system).import_qgroundcontrol_mission(str(path)).mission_items
        commands = {}
        for item in items:
            commands[str(item.command)] = commands.get(str(item.command), 0) + 1
        return {"count": len(items), "commands": commands}


def check_kml(path):
    from fastkml import kml

    doc = kml.KML.parse(path)  # raises on what is not KML
    folders = {}

    def walk(feature, folder):
        for f in getattr(feature, "features", []) or []:
            if type(f).__name__ == "Placemark":
                kinds = folders.setdefault(folder, {})
                kind = type(f.geometry).__name__
                kinds[kind] = kinds.get(kind, 0) + 1
            else:
                walk(f, f.name or folder)

    walk(doc, None)
    print(json.dumps({"folders": folders}))


if __name__ == "__main__":
    checks = {"geojson": check_geojson, "data-yaml": check_data_yaml, "wpl": check_wpl, "plan": check_plan, "kml": check_kml}
    if len(sys.argv) != 3 or sys.argv[1] not in checks:
        fail(__doc__)
    checks[sys.argv[1]](sys.argv[2])
