"""Shared strategies: the thesis' Full parameter box (MODEL.md section 6)."""

from hypothesis import strategies as st

F_MAX = st.floats(0.0, 200.0)
L_OPT = st.floats(0.095 * 0.724, 0.095 * 1.615)
MOMENT_ARM = st.floats(0.001, 0.0633 * 1.105 * 2)
ANGLE = st.floats(-1.2, 1.2)
ANGULAR_VELOCITY = st.floats(-30.0, 30.0)
UNIT = st.floats(0.0, 1.0)
W = st.sampled_from([0.56, 0.62])
