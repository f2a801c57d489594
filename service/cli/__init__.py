"""The `handover` command line (the planner's; the robot side's is `handover-robot`, in `clients`)."""

import sys
from importlib.util import find_spec

if find_spec("torch") is None or find_spec("pydantic_settings") is None:
    sys.exit(
        "handover: the planner is not installed here: pip install 'handover-planner[server]' "
        "(the robot side's commands are `handover-robot`)"
    )
