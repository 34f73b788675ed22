"""REST routers, one per resource (docs/api.md). ``ROUTERS`` is what the app mounts."""

from server.api import (compensate, cpgs, drive, experiments, gait, legs, network, recordings, replay, run, state,
                        view3d)

ROUTERS = (
    state.router,
    cpgs.router,
    network.router,
    gait.router,
    legs.router,
    drive.router,
    run.router,
    experiments.router,
    recordings.router,
    replay.router,
    compensate.router,
    view3d.router,
)
