"""Layout of the parameter vector, status codes, dissipation channels and flags shared by the
Python side and the compiled kernels (plain integer constants, frozen by numba at compile time).
"""
from __future__ import annotations

# --- parameter vector (float64) indices -------------------------------------------------
P_RADIUS = 0        # grain radius r [m]
P_MASS = 1          # grain mass m [kg]
P_INERTIA = 2       # moment of inertia I [kg m^2]
P_DT = 3            # time step [s]
P_RED_R = 4         # reduced radius R = r/2 [m]
P_RED_M = 5         # reduced mass m* = m/2 [kg]
P_FC = 6            # F_c [N]
P_DELTA0 = 7        # delta_0 [m]
P_DELTAC = 8        # delta_c [m]
P_KR = 9            # k_r [N/m]
P_KS = 10           # k_s [N/m]
P_KT = 11           # k_t [N m]
P_XIR2 = 12         # xi_crit^2 (rolling) [m^2]
P_XIS2 = 13         # xi_s,crit^2 (sliding) [m^2]
P_PHIC = 14         # phi_c (twisting) [rad]
P_ETA = 15          # JKR normal dashpot eta [kg/s]
P_ESTAR = 16        # E* [Pa]
P_GSTAR = 17        # G* [Pa]
P_MU = 18           # Coulomb mu
P_BETA = 19         # Hertz damping beta = ln e / sqrt(ln^2 e + pi^2) (<= 0)
P_GX = 20           # gravity [m/s^2]
P_GY = 21
P_GZ = 22
P_HALF_SKIN2 = 23   # (skin/2)^2 [m^2]: rebuild threshold on squared displacement
P_CUTOFF = 24       # neighbour-list cutoff 2 r + skin [m]
P_FORM = 25         # contact-making distance 2 r [m]
P_MAX_OVERLAP = 26  # compression beyond which grains count as interpenetrated [m]
P_PAR = 27          # 1.0: more than one numba thread is available (set before every call)
P_WALL_Z = 28       # (unused since the walls moved to the wall table; kept for the layout)
P_WALL_ESTAR = 29   # (unused, see P_WALL_Z)
NPARAM = 30

# --- wall table (float64, one row per axis-aligned plane wall; kernels with WALL only) -----
W_AXIS = 0          # 0, 1, 2 for a plane x, y, z = const
W_SIDE = 1          # +1: grains live on the + side (normal +e_axis); -1: on the - side
W_POS = 2           # plane position [m]
W_ESTAR = 3         # grain-wall E*: 1/E* = (1 - nu^2)/E + (1 - nu_w^2)/E_w [Pa]
W_GSTAR = 4         # grain-wall G*: 1/G* = 2(2 - nu)(1 + nu)/E + 2(2 - nu_w)(1 + nu_w)/E_w [Pa]
W_BETA = 5          # ln e_w / sqrt(ln^2 e_w + pi^2) (<= 0; 0 = elastic)
W_MU = 6            # grain-wall Coulomb coefficient
NWPARAM = 7

# --- dissipation channels (global totals array) ------------------------------------------
D_BREAK = 0         # energy stored in contacts when they break (normal + tangential springs)
D_FORM = 1          # -U_n at the first step of a contact (discrete-time formation, see README)
D_ROLL = 2
D_SLIDE = 3
D_TWIST = 4
D_DAMP = 5
NCHAN = 6
CHANNEL_NAMES = ("breaking", "formation", "rolling", "sliding", "twisting", "damping")

# --- counters (int64 array) --------------------------------------------------------------
K_NPAIR = 0         # live contacts
K_REBUILDS = 1      # neighbour-list rebuilds
K_FORMED = 2        # contacts made (cumulative)
K_BROKEN = 3        # contacts broken (cumulative)
K_STEP = 4          # global step counter
K_CORR_R = 5        # (reserved)
NCOUNT = 8

# --- status (int64 array returned by advance) --------------------------------------------
S_CODE = 0
S_INDEX = 1
S_INDEX2 = 2
S_DONE = 3
NSTATUS = 4

ST_OK = 0
ST_NAN = 1          # non-finite position/velocity/force at grain S_INDEX
ST_OVERLAP = 2      # contact S_INDEX compressed beyond P_MAX_OVERLAP
ST_CAPACITY = 3     # a table could not grow

# --- contact flags (pint[:, 2]) ----------------------------------------------------------
FLAG_LIVE = 0
FLAG_BROKEN = 1
FLAG_NEW = 2        # made in this step (no pointer rotation; books -U at formation)
FLAG_FRESH = 3      # made in the previous step (books the formation step's kinetic work)

#: grains / contacts per parallel work block. Sums are formed per block in index order and the
#: block results added serially, so results do not depend on the thread count or scheduling.
BLOCK = 64
#: smallest number of grains/contacts for which a loop enters a parallel region
PAR_MIN = 2048
