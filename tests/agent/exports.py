"""Foreign stand exports written from simulated recordings, and the mappings that read them.

The exports are written here from the engine's SI channels with plain arithmetic (no
code of the agent), so a test can compare what the agent converts with the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from models.quarter_car import QuarterCar
from models.recording import Recording
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle

STANDARD_GRAVITY_M_S2 = 9.80665


@cache
def simulated(wheel: str = "FL", seed: int = 1, vehicle: str = "opel-agila-rear") -> Recording:
    """A simulated standard test of one wheel (SI units, stand-recording/1 in memory)."""
    qc = QuarterCar.from_vehicle(load_vehicle(vehicle), 1.0)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed, wheel=wheel, stand_id="stand-1"))
    return rec


def _rows(columns: list[tuple[np.ndarray, str]], delimiter: str, decimal: str) -> list[str]:
    text = [[fmt % x for x in values] for values, fmt in columns]
    rows = [delimiter.join(cells) for cells in zip(*text, strict=True)]
    return [r.replace(".", decimal) for r in rows] if decimal != "." else rows


@dataclass(frozen=True)
class Layout:
    """A stand's export layout: its mapping (TOML) and how it writes a recording."""

    name: str
    mapping_toml: str

    def file_name(self, vin: str, wheel: str) -> str:
        """The file name this stand gives an export."""
        return {
            "semicolon_kn": f"{vin}_{wheel}.csv",
            "dan_reversed": f"run-{wheel}.txt",
            "header_block": f"messung {wheel.lower()}.csv",
        }[self.name]

    def export(self, rec: Recording, vin: str) -> bytes:
        """The recording as this stand would export it."""
        ch = rec.channels
        t, z, f = ch["time_s"], ch["plate_displacement_m"], ch["plate_force_N"]
        a = ch["plate_acceleration_m_s2"]
        if self.name == "semicolon_kn":
            # mm + kN + ms, semicolon, decimal comma, acceleration in g; no header block.
            cols = [(t * 1e3, "%.3f"), (z * 1e3, "%.6f"), (f / 1e3, "%.7f")]
            cols.append((a / STANDARD_GRAVITY_M_S2, "%.7f"))
            lines = ["t_ms;z_mm;F_kN;a_g", *_rows(cols, ";", ",")]
        elif self.name == "dan_reversed":
            # daN with the force sign reversed (tension positive), seconds and metres.
            cols = [(t, "%.6f"), (z, "%.9f"), (-f / 10.0, "%.5f")]
            lines = ["time,disp,force_daN", *_rows(cols, ",", ".")]
        else:
            # A header block of the stand's own, tab-separated, a line of units.
            meta = rec.meta
            lines = [
                "Pruefstand: EUSAMA-X 3000",
                f"Fahrgestellnummer: {vin}",
                f"Rad: {meta.wheel}",
                f"Plattenmasse: {meta.plate_mass_kg:.4f}".replace(".", ",") + " kg",
                f"Radlast: {meta.static_force_n / 10:.3f}".replace(".", ",") + " daN",
                "",
                "Zeit\tWeg\tKraft\tBeschl",
                "[ms]\t[mm]\t[N]\t[m/s^2]",
                *_rows([(t * 1e3, "%.3f"), (z * 1e3, "%.6f"), (f, "%.4f"), (a, "%.5f")], "\t", ","),
            ]
        return ("\r\n".join(lines) + "\r\n").encode()


SEMICOLON_KN = Layout(
    "semicolon_kn",
    """
[csv]
delimiter = ";"
decimal = ","
[columns]
time = { name = "t_ms", unit = "ms" }
plate_displacement = { name = "z_mm", unit = "mm" }
force = { name = "F_kN", unit = "kN" }
plate_acceleration = { name = "a_g", unit = "g" }
[meta]
vin = { from = "filename", pattern = "^([A-HJ-NPR-Z0-9]{17})_" }
wheel = { from = "filename", pattern = "_(FL|FR|RL|RR)\\\\." }
plate_mass_kg = PLATE_MASS
""",
)

DAN_REVERSED = Layout(
    "dan_reversed",
    """
[columns]
time = { name = "time", unit = "s" }
plate_displacement = { name = "disp", unit = "m" }
force = { name = "force_daN", unit = "daN", sign = -1 }
[meta]
vin = { from = "command_line" }
wheel = { from = "filename", pattern = "run-(FL|FR|RL|RR)" }
plate_mass_kg = { from = "self_test", file = "SELF_TEST" }
force_delay_s = { from = "stand" }
""",
)

HEADER_BLOCK = Layout(
    "header_block",
    """
[csv]
delimiter = "\\t"
decimal = ","
skip_lines = 6
skip_after_header = 1
[columns]
time = { name = "Zeit", unit = "ms" }
plate_displacement = { name = "Weg", unit = "mm" }
force = { name = "Kraft", unit = "N" }
plate_acceleration = { name = "Beschl", unit = "m/s^2" }
[meta]
vin = { from = "header", key = "Fahrgestellnummer" }
wheel = { from = "header", key = "Rad" }
plate_mass_kg = { from = "header", key = "Plattenmasse", unit = "kg" }
static_force_N = { from = "header", key = "Radlast", unit = "daN" }
stand_id = "EUSAMA-X 3000"
""",
)

LAYOUTS = (SEMICOLON_KN, DAN_REVERSED, HEADER_BLOCK)
