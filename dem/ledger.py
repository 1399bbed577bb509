"""The DEM's layout, named once: energy-ledger columns, mechanisms, contact classes, walls.

The ledger is a row of ``NLEDGER`` cumulative sums per particle (dem/kernels.py fills it,
``Sample.ledger`` sums it over particles). Its columns:

  ``DISSIPATION`` (0..7)  J   work of the dissipative forces, contact-major: the row
                              ``[contact, mechanism]`` of ``ledger[DISSIPATION].reshape(DISSIPATION_SHAPE)``
                              is column ``dissipation_column(contact, mechanism)``
  ``INPUT_WORK`` (8)      J   work of the container on the particles, ∫ F_wall→particle · v_container dt
  ``SPRING_EXCHANGE`` (9, 10)  J   energy absorbed by particle–particle / particle–wall tangential
                              springs through the change of their stiffness with the overlap
                              (Mindlin S_t ∝ sqrt(δ)): a term of the balance, not a dissipation
  ``WALL_IMPULSE`` (11..13)  N s  z impulse of each wall (``WALLS`` order) on the particles, ∫ F_z dt
  ``AIR_DRAG`` (14)       J   work of the interstitial air's drag relative to the air, −∫ F_air · (v − v_air) dt
                              (dem/air.py; zero without air); its work with the air, ∫ F_air · v_air dt, is
                              the container's (the air moves with it) and goes into ``INPUT_WORK``

Plain ints and slices, so that the Warp kernels read them as compile-time constants and
NumPy code slices with them; nothing here imports Warp.
"""

MECHANISMS = ("normal_damping", "tangential_damping", "sliding", "rolling")
NORMAL_DAMPING, TANGENTIAL_DAMPING, SLIDING, ROLLING = range(4)

CONTACTS = ("particle_particle", "particle_wall")
PARTICLE_PARTICLE, PARTICLE_WALL = range(2)

# the order of every per-wall axis the DEM emits (wall forces, impulses, heat, wall springs)
WALLS = ("bottom", "side", "lid")
BOTTOM, SIDE, LID = range(3)


def dissipation_column(contact: int, mechanism: int) -> int:
    """Ledger column of one mechanism in one contact class."""
    return contact * len(MECHANISMS) + mechanism


# particle-particle and particle-wall columns of each mechanism, as the kernels book them
PP_NORMAL_DAMPING = dissipation_column(PARTICLE_PARTICLE, NORMAL_DAMPING)
PP_TANGENTIAL_DAMPING = dissipation_column(PARTICLE_PARTICLE, TANGENTIAL_DAMPING)
PP_SLIDING = dissipation_column(PARTICLE_PARTICLE, SLIDING)
PP_ROLLING = dissipation_column(PARTICLE_PARTICLE, ROLLING)
PW_NORMAL_DAMPING = dissipation_column(PARTICLE_WALL, NORMAL_DAMPING)
PW_TANGENTIAL_DAMPING = dissipation_column(PARTICLE_WALL, TANGENTIAL_DAMPING)
PW_SLIDING = dissipation_column(PARTICLE_WALL, SLIDING)
PW_ROLLING = dissipation_column(PARTICLE_WALL, ROLLING)

DISSIPATION = slice(0, len(CONTACTS) * len(MECHANISMS))
DISSIPATION_SHAPE = (len(CONTACTS), len(MECHANISMS))
INPUT_WORK = DISSIPATION.stop
EXCHANGE_PP = INPUT_WORK + 1
EXCHANGE_PW = INPUT_WORK + 2
SPRING_EXCHANGE = slice(EXCHANGE_PP, EXCHANGE_PW + 1)  # in CONTACTS order
IMPULSE_BOTTOM = SPRING_EXCHANGE.stop + BOTTOM
IMPULSE_SIDE = SPRING_EXCHANGE.stop + SIDE
IMPULSE_LID = SPRING_EXCHANGE.stop + LID
WALL_IMPULSE = slice(IMPULSE_BOTTOM, IMPULSE_LID + 1)  # in WALLS order
AIR_DRAG = WALL_IMPULSE.stop
NLEDGER = AIR_DRAG + 1
