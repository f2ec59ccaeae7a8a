"""The Thymio IR response table (Webots Thymio2 model; see :mod:`.ir_model` for why), numpy only."""

import numpy as np

#: Table distances [m] (Webots Thymio2: 0…9 cm, then 0 at 9.33 cm).
TABLE_DISTANCE = np.array(
    [0.00, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.0933], dtype=np.float64
)
#: Raw ``prox.horizontal`` values at :data:`TABLE_DISTANCE`.
TABLE_VALUE = np.array(
    [4235.0, 4279.0, 4139.0, 3515.0, 2965.0, 2570.0, 2248.0, 1941.0, 1597.0, 1195.0, 0.0],
    dtype=np.float64,
)
#: Beyond this distance [m] a sensor reads 0.
MAX_RANGE = float(TABLE_DISTANCE[-1])
#: Largest noise-free value in the table.
MAX_VALUE = float(TABLE_VALUE.max())
