"""Write each package's config/*.yaml from its node's parameter specs (make config)."""
from pathlib import Path

from auv_adaptive_control.allocator_config import ALLOCATOR_PARAMETERS
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_common.core.parameters import to_yaml
from auv_sim_plant.config import PLANT_PARAMETERS
from auv_trajectory.config import TRAJECTORY_PARAMETERS

FILES = ((CONTROLLER_PARAMETERS, 'auv_adaptive_control/config/controller.yaml'),
         (ALLOCATOR_PARAMETERS, 'auv_adaptive_control/config/allocator.yaml'),
         (PLANT_PARAMETERS, 'auv_sim_plant/config/plant.yaml'),
         (TRAJECTORY_PARAMETERS, 'auv_trajectory/config/trajectory.yaml'))


def main(root: Path | None = None) -> None:
    root = Path.cwd() if root is None else root     # the repository root (make config)
    for spec, path in FILES:
        (root / path).write_text(to_yaml(spec))
        print('wrote', path)


if __name__ == '__main__':
    main()
