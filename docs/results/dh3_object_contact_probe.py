"""Do the random URDFs' own contact settings make dh3's labels flip? (dh3_ceiling.md,
section 21.)

Every pybullet_data random URDF carries ``<contact>`` with contact_erp 1.0, contact_cfm 0.0
and inertia_scaling 3.0, which the harness keeps (it overrides only the friction). The dh3
validation trials on random URDFs are run once exactly and once with the hand base moved
3 mm and turned 3 degrees (`replay_outcomes`' directions, as in sections 3-6), with the URDF
as shipped or with some of those tags dropped. Validation only. From the repository root:

    python docs/results/dh3_object_contact_probe.py protocol drop_erp_cfm drop_all
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from dh3_timestep_probe import exact_and_jittered, label_stats  # sections 3-6's runs

from services.scorer.datagen import replay_outcomes
from services.scorer.train import load_records, record_groups

ROOT = Path("data/scorer/v2/validation")
OUT = Path(__file__).with_suffix(".json")
# setting -> the <contact> tags removed from each random URDF
SETTINGS: dict[str, tuple[str, ...]] = {
    "protocol": (),
    "drop_erp_cfm": ("contact_erp", "contact_cfm"),
    "drop_all": ("contact_erp", "contact_cfm", "inertia_scaling", "rolling_friction"),
}


def _install(setting: str) -> None:
    """Makes `build_asset` load random URDFs with the setting's tags removed (probe only)."""
    import sim_harness.objects as objects

    dropped = SETTINGS[setting]
    if not dropped or getattr(objects, "_contact_probe", None) == setting:
        return
    shipped = objects.__dict__.get("_shipped_random_urdf_asset", objects._random_urdf_asset)
    directory = Path(tempfile.mkdtemp(prefix=f"adavlg_{setting}_"))

    def asset(spec: objects.ObjectSpec) -> objects.ObjectAsset:
        a = shipped(spec)
        text = a.urdf_path.read_text()
        for tag in dropped:
            text = re.sub(rf"\s*<{tag}\b[^>]*/>", "", text)
        text = re.sub(r'filename="([^"/]+)"', rf'filename="{a.urdf_path.parent}/\1"', text)
        path = directory / a.urdf_path.name
        path.write_text(text)
        return dataclasses.replace(a, urdf_path=path)

    objects._shipped_random_urdf_asset = shipped
    objects._random_urdf_asset = asset
    objects._contact_probe = setting


def _labels(job: tuple[list[dict], float, float, str]) -> list[int]:
    records, jitter_m, jitter_deg, setting = job
    _install(setting)
    return [o.label for o in replay_outcomes(records, jitter_m, jitter_deg)]


def main(settings: list[str]) -> None:
    unknown = set(settings) - set(SETTINGS)
    if unknown:
        raise SystemExit(f"unknown settings {sorted(unknown)}; known: {sorted(SETTINGS)}")
    records = [r for r in load_records(ROOT)
               if r["hand"] == "dh3" and r["object_kind"] == "random_urdf"]
    groups = [[records[i] for i in idx] for idx in record_groups(records).values()]
    recorded = np.array([r["label"] for g in groups for r in g])
    rows = json.loads(OUT.read_text()) if OUT.exists() else []
    for setting in settings:
        # a fresh pool per setting: the patch lives in the worker processes
        with ProcessPoolExecutor(2) as pool:
            runs = exact_and_jittered(pool, _labels, groups, setting, setting)
        rows.append({"setting": setting, "dropped_tags": list(SETTINGS[setting]),
                     **label_stats(runs, recorded)})
        print(json.dumps(rows[-1]))
        OUT.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:] or ["protocol"])
