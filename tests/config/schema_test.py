#!/usr/bin/python3
"""config/tankd.schema.json, config/scenario.schema.json and
config/experiment.schema.json against the reader (tank-config-reference
--validate, --validate-scenario, --validate-experiment).

The schemas are valid JSON Schema 2020-12; every shipped config, a config of
every schema default and every shipped scenario pass both the schema and the
reader; every shipped experiment and every shipped scenario (a scenario is an
experiment) pass the experiment schema and reader; each broken document below
fails both. Run with Debian's /usr/bin/python3 (python3-jsonschema).
"""
import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile

try:
    import jsonschema
except ImportError:
    print("schema_test: python3-jsonschema is missing: apt-get install python3-jsonschema (make deps), "
          "and run this with /usr/bin/python3", file=sys.stderr)
    sys.exit(1)

SHIPPED = ["config/tankd.json", "config/tankd-demo.json", "config/tankd-rig.json",
           "hil/uml/systemd-boot/tankd-test.json"]

# name -> a document both the schema and the reader must reject.
BROKEN = {
    "unknown section": {"modle": {"tank_area_m2": 0.0154}},
    "unknown key": {"model": {"delay": 2.0}},
    "unknown nested key": {"driver": {"socketcan": {"bitrate": 500000}}},
    "number as string": {"model": {"tank_area_m2": "0.0154"}},
    "open lower bound": {"model": {"tank_area_m2": 0}},
    "closed upper bound": {"model": {"delay_s": 61}},
    "open lower bound of a step": {"sim": {"step_s": 0}},
    "unknown choice": {"control": {"mode": "pid"}},
    "choice as number": {"control": {"mode": 1}},
    "two coefficients": {"model": {"inlet_gain_coeffs": [0.68, -0.6614]}},
    "coefficient as string": {"model": {"inlet_gain_coeffs": [0.68, "-0.6614", 0.7857]}},
    "integer out of range": {"loop": {"rt_priority": 120}},
    "integer with a fraction": {"loop": {"rt_priority": 50.5}},
    "boolean as string": {"loop": {"lock_memory": "yes"}},
    "interface name too long": {"driver": {"socketcan": {"interface": "a_very_long_ifname0"}}},
    "empty interface name": {"driver": {"socketcan": {"interface": ""}}},
    "CAN ID beyond 11 bits": {"driver": {"socketcan": {"level_sensor_id": 2048}}},
    "negative gid": {"control": {"allowed_gids": [100, -1]}},
    "uid -1 as unsigned": {"control": {"allowed_uids": [4294967295]}},
    "ids not an array": {"control": {"allowed_uids": 0}},
    "negative seed": {"sim": {"seed": -1}},
    "section as array": {"sim": [0.001]},
    "section as null": {"control": None},
    "document not an object": [{"model": {}}],
}


# name -> a scenario both the scenario schema and the reader must reject.
BROKEN_SCENARIOS = {
    "no duration": {"name": "x", "faults": []},
    "zero duration": {"duration_s": 0},
    "duration as string": {"duration_s": "150"},
    "unknown key": {"duration_s": 150, "fault": []},
    "name as number": {"name": 5, "duration_s": 150},
    "faults not an array": {"duration_s": 150, "faults": {"type": "leak", "area_m2": 1e-5}},
    "too many faults": {"duration_s": 150, "faults": [{"type": "sensor_nan"}] * 33},
    "fault without type": {"duration_s": 150, "faults": [{"alpha": 0.7, "start_s": 80}]},
    "unknown fault type": {"duration_s": 150, "faults": [{"type": "bias", "amplitude_m3_s": 1e-5}]},
    "alpha zero": {"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "alpha": 0}]},
    "loss of effectiveness without alpha": {"duration_s": 150, "faults": [{"type": "loss_of_effectiveness"}]},
    "leak without area": {"duration_s": 150, "faults": [{"type": "leak"}]},
    "parameter of another type": {"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "alpha": 0.7}]},
    "zero period": {"duration_s": 150, "faults": [{"type": "additive", "amplitude_m3_s": 2e-5, "period_s": 0}]},
    "negative start": {"duration_s": 150, "faults": [{"type": "sensor_silence", "start_s": -5}]},
    "misspelt fault key": {"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "strat_s": 80}]},
    "unknown bus fault type": {"duration_s": 10, "bus_faults": [{"type": "jam"}]},
    "parameter on a bus fault": {"duration_s": 10, "bus_faults": [{"type": "drop", "flow_m3_s": 1e-3}]},
    "overrides not an object": {"duration_s": 150, "overrides": [1]},
    "overrides out of range": {"duration_s": 150, "overrides": {"sim": {"input_delay_s": 90}}},
    "overrides unknown section": {"duration_s": 150, "overrides": {"pump": {}}},
    "an experiment's setpoint schedule": {"duration_s": 150, "setpoint": [{"at_s": 0, "m": 0.3}]},
    "an experiment's law switches": {"duration_s": 150, "mode": [{"at_s": 0, "law": "ftc"}]},
}


# name -> an experiment both the experiment schema and the reader must reject.
BROKEN_EXPERIMENTS = {
    "scenario problem": {"duration_s": 150, "faults": [{"type": "leak"}]},
    "setpoint not an array": {"duration_s": 150, "setpoint": {"at_s": 0, "m": 0.3}},
    "setpoint without m": {"duration_s": 150, "setpoint": [{"at_s": 0}]},
    "setpoint without at_s": {"duration_s": 150, "setpoint": [{"m": 0.3}]},
    "negative at_s": {"duration_s": 150, "setpoint": [{"at_s": -1, "m": 0.3}]},
    "m above any level": {"duration_s": 150, "setpoint": [{"at_s": 0, "m": 3}]},
    "negative ramp": {"duration_s": 150, "setpoint": [{"at_s": 0, "m": 0.3, "ramp_s": -1}]},
    "misspelt ramp": {"duration_s": 150, "setpoint": [{"at_s": 0, "m": 0.3, "ramp": 10}]},
    "too many setpoints": {"duration_s": 150, "setpoint": [{"at_s": i, "m": 0.3} for i in range(65)]},
    "unknown law": {"duration_s": 150, "mode": [{"at_s": 0, "law": "pid"}]},
    "switch without law": {"duration_s": 150, "mode": [{"at_s": 0}]},
    "unknown key in a switch": {"duration_s": 150, "mode": [{"at_s": 0, "law": "ftc", "m": 0.3}]},
    "too many switches": {"duration_s": 150, "mode": [{"at_s": i, "law": "ftc"} for i in range(17)]},
}


def schema_defaults(schema):
    """A document with every key of the schema at its default."""
    doc = {}
    for name, prop in schema.get("properties", {}).items():
        if prop.get("type") == "object":
            doc[name] = schema_defaults(prop)
        elif "default" in prop:
            doc[name] = prop["default"]
    return doc


def reader_accepts(tool, doc, tmp, mode="--validate"):
    path = os.path.join(tmp, "doc.json")
    with open(path, "w") as f:
        json.dump(doc, f)
    r = subprocess.run([tool, mode, path], capture_output=True, text=True)
    if r.returncode not in (0, 78):
        raise SystemExit(f"schema_test: {tool} --validate failed ({r.returncode}): {r.stdout}{r.stderr}")
    return r.returncode == 0, r.stdout.strip()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--tool", required=True, help="tank-config-reference")
    args = ap.parse_args()

    with open(os.path.join(args.source_dir, "config/tankd.schema.json")) as f:
        schema = json.load(f)
    with open(os.path.join(args.source_dir, "config/scenario.schema.json")) as f:
        scenario_schema = json.load(f)
    with open(os.path.join(args.source_dir, "config/experiment.schema.json")) as f:
        experiment_schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator.check_schema(scenario_schema)
    jsonschema.Draft202012Validator.check_schema(experiment_schema)
    validators = {"--validate": jsonschema.Draft202012Validator(schema),
                  "--validate-scenario": jsonschema.Draft202012Validator(scenario_schema),
                  "--validate-experiment": jsonschema.Draft202012Validator(experiment_schema)}
    failures = []
    checked = 0
    failed_docs = 0

    def schema_errors(doc, mode="--validate"):
        return [f"{'/'.join(map(str, e.absolute_path)) or '(root)'}: {e.message}"
                for e in validators[mode].iter_errors(doc)]

    with tempfile.TemporaryDirectory() as tmp:
        good = [(f, json.load(open(os.path.join(args.source_dir, f))), "--validate") for f in SHIPPED]
        good.append(("every schema default", schema_defaults(schema), "--validate"))
        scenarios = sorted(glob.glob(os.path.join(args.source_dir, "config/scenarios/*.json")))
        if len(scenarios) < 5:
            failures.append(f"only {len(scenarios)} shipped scenarios found")
        good += [(os.path.relpath(f, args.source_dir), json.load(open(f)), "--validate-scenario") for f in scenarios]
        experiments = sorted(glob.glob(os.path.join(args.source_dir, "config/experiments/*.json")))
        if not experiments:
            failures.append("no shipped experiments found")
        good += [(os.path.relpath(f, args.source_dir) + " (as an experiment)", json.load(open(f)),
                  "--validate-experiment") for f in scenarios + experiments]
        for name, doc, mode in good:
            checked += 1
            before = len(failures)
            errors = schema_errors(doc, mode)
            ok, said = reader_accepts(args.tool, doc, tmp, mode)
            if errors:
                failures.append(f"{name}: rejected by the schema: {errors}")
            if not ok:
                failures.append(f"{name}: rejected by the reader: {said}")
            failed_docs += len(failures) > before
        broken = [(name, doc, "--validate") for name, doc in BROKEN.items()]
        broken += [(name, doc, "--validate-scenario") for name, doc in BROKEN_SCENARIOS.items()]
        broken += [(name, doc, "--validate-experiment") for name, doc in BROKEN_EXPERIMENTS.items()]
        for name, doc, mode in broken:
            checked += 1
            before = len(failures)
            errors = schema_errors(doc, mode)
            ok, said = reader_accepts(args.tool, doc, tmp, mode)
            if not errors:
                failures.append(f"broken document '{name}' passes the schema: {json.dumps(doc)}")
            if ok:
                failures.append(f"broken document '{name}' passes the reader: {json.dumps(doc)}")
            failed_docs += len(failures) > before

    for f in failures:
        print("schema_test: FAIL: " + f, file=sys.stderr)
    print(f"schema_test: {checked - failed_docs} documents passed, {failed_docs} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
