"""REST routers, one per resource (issue 4). ``ROUTERS`` is what the app mounts."""

from server.api import compensate, cpgs, drive, experiments, gait, legs, network, recordings, run, state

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
    compensate.router,
)
