"""The small thermal_transient plate case that several app and io tests run or alter."""

#: 6 x 2 divisions of the 0.3 m x 0.1 m conduction plate, x = 0 held at 793.15 K, 10 steps of 10 s.
PLATE_CASE = """
[case]
name = "plate"
analysis = "thermal_transient"

[geometry]
shape = "rectangle"
origin_m = [0.0, 0.0]
size_m = [0.3, 0.1]
divisions = [6, 2]

[material]
density_kg_m3 = 7850.0
conductivity_W_mK = 46.0
heat_capacity_J_kgK = 500.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = 793.15

[time]
end_s = 100.0
dt_s = 10.0
"""


def plate_case(name: str = "plate", end_s: float = 100.0, dt_s: float = 10.0, probe_x: float | None = None,
               output: str = "") -> str:
    """PLATE_CASE renamed and retimed, with a probe at (probe_x, 0.05) and an [output] body when given."""
    text = (PLATE_CASE.replace('name = "plate"', f'name = "{name}"')
            .replace("end_s = 100.0", f"end_s = {end_s!r}").replace("dt_s = 10.0", f"dt_s = {dt_s!r}"))
    if probe_x is not None:
        text += f'\n[[probe]]\nname = "mid"\npoint = [{probe_x!r}, 0.05]\n'
    if output:
        text += f"\n[output]\n{output}\n"
    return text
