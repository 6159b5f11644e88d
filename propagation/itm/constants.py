"""Constants, flags and codes of ITM version 1.2.2 (NTIA/ITS).

Warning flags are bit values, as NTIA defines them (see ERRORS_AND_WARNINGS.md in tests/data/itm).
"""

THIRD = 1.0 / 3.0
SQRT2 = 2.0 ** 0.5
A_0_M = 6370e3      #: actual earth radius used by the smooth-earth diffraction [m]
A_9000_M = 9000e3   #: 9000 km effective radius used by the variability [m]
GAMMA_A = 157e-9    #: curvature of the actual earth [1/m]

WARN_TX_TERMINAL_HEIGHT = 0x0001
WARN_RX_TERMINAL_HEIGHT = 0x0002
WARN_FREQUENCY = 0x0004
WARN_PATH_DISTANCE_TOO_BIG_1 = 0x0008
WARN_PATH_DISTANCE_TOO_BIG_2 = 0x0010
WARN_PATH_DISTANCE_TOO_SMALL_1 = 0x0020
WARN_PATH_DISTANCE_TOO_SMALL_2 = 0x0040
WARN_TX_HORIZON_ANGLE = 0x0080
WARN_RX_HORIZON_ANGLE = 0x0100
WARN_TX_HORIZON_DISTANCE_1 = 0x0200
WARN_RX_HORIZON_DISTANCE_1 = 0x0400
WARN_TX_HORIZON_DISTANCE_2 = 0x0800
WARN_RX_HORIZON_DISTANCE_2 = 0x1000
WARN_EXTREME_VARIABILITIES = 0x2000
WARN_SURFACE_REFRACTIVITY = 0x4000

MODE_LINE_OF_SIGHT = 1
MODE_DIFFRACTION = 2
MODE_TROPOSCATTER = 3
MODE_NAMES = {MODE_LINE_OF_SIGHT: "line of sight", MODE_DIFFRACTION: "diffraction",
              MODE_TROPOSCATTER: "troposcatter"}

MDVAR_SINGLE_MESSAGE = 0
MDVAR_ACCIDENTAL = 1
MDVAR_MOBILE = 2
MDVAR_BROADCAST = 3

CLIMATES = {1: "equatorial", 2: "continental subtropical", 3: "maritime subtropical", 4: "desert",
            5: "continental temperate", 6: "maritime temperate over land", 7: "maritime temperate over sea"}
