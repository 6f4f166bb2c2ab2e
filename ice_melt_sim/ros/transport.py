"""The DDS transport the node sets for itself (before rclpy is imported)."""

import os

# Fast DDS's defaults drop most large clouds (a 512 KiB shared-memory segment); set a transport
# with big buffers unless the user chose one (shared/notes: lossless 240k-point clouds with it).
DEFAULT_FASTDDS_TRANSPORTS = "DEFAULT?sockets_size=64MB"


def configure_transport() -> None:
    if not any(k in os.environ for k in ("FASTDDS_BUILTIN_TRANSPORTS", "FASTRTPS_DEFAULT_PROFILES_FILE",
                                          "FASTDDS_DEFAULT_PROFILES_FILE")):
        os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = DEFAULT_FASTDDS_TRANSPORTS
