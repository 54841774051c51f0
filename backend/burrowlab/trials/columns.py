"""Sample column names, in the order the CSV and the JSON carry them."""

from burrowlab.robot.body import MOTOR_NAMES

SENSORS = ("head", "mid", "tail")
CMD_COLUMNS = tuple(f"cmd_{m}" for m in MOTOR_NAMES)
POS_COLUMNS = tuple(f"pos_{m}" for m in MOTOR_NAMES)
FIELD_COLUMNS = tuple(f"b_{s}_{axis}" for s in SENSORS for axis in "xyz")
HEIGHT_COLUMNS = tuple(f"height_{s}_cm" for s in SENSORS)
HEALTH_COLUMNS = ("max_load_pct", "min_voltage_v", "max_temperature_c")
SAMPLE_VALUE_COLUMNS = ("seq", "t_s", *CMD_COLUMNS, *POS_COLUMNS, *FIELD_COLUMNS, *HEIGHT_COLUMNS, *HEALTH_COLUMNS)
CSV_COLUMNS = ("trial_id", "strategy", "seed", *SAMPLE_VALUE_COLUMNS)
