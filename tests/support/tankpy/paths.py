"""Where things are: the source tree, the shipped config, work directories."""
import json
import os
import tempfile
from pathlib import Path

SOURCE_DIR = Path(__file__).resolve().parents[3]
SHIPPED_CONFIG = SOURCE_DIR / "config" / "tankd.json"


def write_config(path, patch):
    """config/tankd.json with `patch` merged in (one level deep per section), written to `path`; returns `path`."""
    cfg = json.loads(SHIPPED_CONFIG.read_text())
    for section, values in patch.items():
        if isinstance(values, dict):
            cfg.setdefault(section, {}).update(values)
        else:
            cfg[section] = values
    path = Path(path)
    path.write_text(json.dumps(cfg, indent=2) + "\n")
    return path


def make_workdir(prefix):
    """A fresh folder under $TMPDIR, else /var/tmp (seen by a User-Mode Linux guest too, unlike the host's /tmp)."""
    return Path(tempfile.mkdtemp(prefix=prefix, dir=os.environ.get("TMPDIR", "/var/tmp")))
