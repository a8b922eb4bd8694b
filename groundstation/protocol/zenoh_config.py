"""``zenoh_config``: the ``zenoh.Config`` of a ``ZenohEndpoints``, for all three
programs (ground station, agent, UI).

The one module of the protocol package that imports zenoh; the package's
``__init__`` does not import it, so ``import groundstation.protocol`` stays free
of zenoh.
"""

from typing import Any

import zenoh

from groundstation.protocol.transport import ZenohEndpoints


def zenoh_config(endpoints: ZenohEndpoints) -> Any:
    """The JSON5 config file (if any) with the set fields of ``endpoints`` written
    over it (``ZenohEndpoints.overrides``).

    Raises:
        zenoh.ZError: the file cannot be read or parsed, or a value is invalid.
    """
    if endpoints.config_file is not None:
        config = zenoh.Config.from_file(str(endpoints.config_file))
    else:
        config = zenoh.Config()
    for path, value in endpoints.overrides():
        config.insert_json5(path, value)
    return config
