"""The README's figures (docs/figures/*.png), drawn from offline runs of the paper's cases.

Each run is the paper's set-up (start at rest at the origin, alpha_hat(0) = 0.5 alpha,
dt = 0.01 s) and is drawn with the figures `auv-bag analyze --plots` writes for a bag; the
offline run equals the lockstep DDS run to 1e-9. Rerun:  make figures
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from auv_bag.analysis import RunData
from auv_bag.plots import figure_files, run_figures
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig

ROOT = Path(__file__).resolve().parents[1]
# (file in docs/figures, the run, which of its figures)
GALLERY = (
    ('case1_position_errors.png',
     dict(scenario='paper-circle', duration=700.0, plant='paper', gamma='paper'),
     'position_errors'),
    ('case2_forces.png',
     dict(scenario='paper-spiral', duration=1500.0, plant='paper', gamma='paper'), 'forces'),
    ('case2_estimates_recommended_gamma.png',
     dict(scenario='paper-spiral', duration=1500.0, plant='paper', gamma='recommended'),
     'estimates'),
)


def run_data(config: SimConfig) -> RunData:
    """The offline run as the figures read a bag: its RunLog and the run's configuration."""
    return RunData(log=run_offline(config),
                   metadata={'auv_run': {'sim_config': json.dumps(config.as_dict())}})


def draw(out_dir: Path, duration_scale: float = 1.0) -> list[Path]:
    """Draw the gallery into ``out_dir``; ``duration_scale`` shortens the runs (tests)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, settings, group in GALLERY:
        config = SimConfig(**{**settings, 'duration': settings['duration'] * duration_scale},
                           start='origin', alpha0=0.5)
        with tempfile.TemporaryDirectory() as tmp:
            run_figures(run_data(config), Path(tmp))
            target = out_dir / name
            shutil.copyfile(Path(tmp) / figure_files(config.scenario)[group], target)
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--out', type=Path, default=ROOT / 'docs' / 'figures')
    args = p.parse_args(argv)
    for path in draw(args.out):
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
