"""Where recordings come from besides the recorder: video files, cameras, streams, imports."""

__all__: list[str] = []
