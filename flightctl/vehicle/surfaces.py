"""The HL-20's seven control surfaces: their order, NASA's position limits and the actuators' rate
limit (aircraft/hl20/README.md; TM-107580), their groups and the coefficients of the uncertainty model. Signs are NASA's: flaps + trailing edge down, rudder +
trailing edge left. Defined once; the JSBSim edge, the allocators, the metrics and the replay read
them from here."""

SURFACE_ORDER = (
    "left_wing_flap",
    "right_wing_flap",
    "left_upper_body_flap",
    "right_upper_body_flap",
    "left_lower_body_flap",
    "right_lower_body_flap",
    "rudder",
)
LIMITS_DEG = (
    (-30.0, 30.0),
    (-30.0, 30.0),
    (-60.0, 0.0),
    (-60.0, 0.0),
    (0.0, 60.0),
    (0.0, 60.0),
    (-30.0, 30.0),
)
SURFACE_RATE_LIMIT_DPS = 30.0  # every surface's actuator rate limit (aircraft/hl20/README.md)

# NASA's six aerodynamic coefficients, each with an uncertainty scale and bias in the definition.
COEFFICIENTS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")
# The surface groups of the aerodynamic uncertainty model (one effectiveness scale per group).
SURFACE_GROUPS = {
    "wing_flaps": ("left_wing_flap", "right_wing_flap"),
    "body_flaps": ("left_upper_body_flap", "right_upper_body_flap", "left_lower_body_flap", "right_lower_body_flap"),
    "rudder": ("rudder",),
}
GROUP_OF_SURFACE = {s: g for g, members in SURFACE_GROUPS.items() for s in members}

# The actuator fault modes of the aircraft definition, per surface (aircraft/hl20/README.md); the first
# three leave the surface no longer controllable (a reconfiguring allocator holds it where it is).
FAULT_KINDS = ("jam", "hardover", "float", "loss_of_effectiveness", "rate_limit")
HELD_FAULT_KINDS = ("jam", "hardover", "float")
