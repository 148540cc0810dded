"""cranecat.record: every run as an MCAP file (JSON-schema channels) and the loop's hook.

    hooks = LoopHooks([Recorder(path)])
    run_loop(io, controller, scenario, dt, hooks=hooks); hooks.stop("finished")
    rec = read_recording(path)        # also a killed run's file, up to the kill
"""
from .observer import Cycle, LoopHooks, Observer, stop_reason
from .reader import Recording, RecordingError, read_recording
from .writer import Recorder, RecordError

__all__ = ["Cycle", "LoopHooks", "Observer", "stop_reason", "Recording", "RecordingError",
           "read_recording", "Recorder", "RecordError"]
