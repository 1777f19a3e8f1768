"""Message type stores: rosbags' Jazzy typestore, extended by the definitions a bag carries."""

from __future__ import annotations

from collections.abc import Mapping

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ros_fdsmc.errors import BagError


def jazzy_typestore() -> Typestore:
    """Return rosbags' typestore of ROS 2 Jazzy's message types (cached by rosbags)."""
    return get_typestore(Stores.ROS2_JAZZY)


def typestore_for(bag_types: Mapping[str, bytes]) -> Typestore:
    """Jazzy's typestore, plus the types of ``bag_types`` (name -> msg definition) it lacks."""
    store = jazzy_typestore()
    missing = {name: data for name, data in bag_types.items() if name not in store.fielddefs}
    if missing:
        store = get_typestore(Stores.EMPTY)
        store.register(jazzy_typestore().fielddefs)
        for name, data in missing.items():
            try:
                store.register(get_types_from_msg(data.decode(), name))
            except Exception as exc:  # noqa: BLE001 - report any parse failure as BagError
                raise BagError(f"cannot register message type {name} from the bag: {exc}") from None
    return store
