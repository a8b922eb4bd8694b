"""``create_app(settings)``: the versioned REST API, whose lifespan owns the service.

Every error is an RFC 9457 problem-details JSON body with a proper status code;
mutating endpoints need ``Authorization: Bearer <token>``. Handlers that talk to
agents are plain ``def`` so FastAPI runs them on its thread pool: a command query
(up to 10 s) never blocks the event loop, and the planner runs in its own thread
with the GIL released by its kernels. The routers, one per resource, are in
``groundstation.api.routers``; the models in ``groundstation.protocol.rest``.
"""

import logging
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.concurrency import run_in_threadpool

from groundstation.api import problems
from groundstation.api.deps import AUTH
from groundstation.api.idempotency import IdempotencyStore
from groundstation.api.limits import BodySizeLimit
from groundstation.api.routers import events, missions, status, vehicles
from groundstation.service import GroundstationService
from groundstation.settings import GroundstationSettings

_log = logging.getLogger(__name__)

MIN_TOKEN_LENGTH = 8

ServiceFactory = Callable[[GroundstationSettings], GroundstationService]


def create_app(
    settings: GroundstationSettings,
    service_factory: ServiceFactory = GroundstationService,
) -> FastAPI:
    """The FastAPI application; its lifespan builds, starts and closes the service.

    Args:
        settings: the ground station's settings; ``api_token`` is required.
        service_factory: builds the service from the settings (tests pass one
            over a fake bus).

    Raises:
        ValueError: no token, or one shorter than 8 characters.
    """
    token = settings.api_token
    if token is None or len(token) < MIN_TOKEN_LENGTH:
        raise ValueError(
            f"api_token must be at least {MIN_TOKEN_LENGTH} characters (GS_API_TOKEN)"
        )

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        service = await run_in_threadpool(service_factory, settings)
        try:
            await run_in_threadpool(service.start)
            app.state.service = service
            yield
        finally:
            app.state.service = None
            await run_in_threadpool(service.close)

    app = FastAPI(
        title="PI swarm ground station",
        version="1",
        description="Start, change and stop path-integral missions; watch vehicles; "
        "download missions' recordings.",
        lifespan=lifespan,
        responses=problems.documented(),
    )
    app.state.settings = settings
    app.state.api_token = token
    app.state.service = None
    app.state.idempotency = IdempotencyStore()
    app.state.stream_slots = events.StreamSlots(settings.api_max_event_streams)
    problems.install(app)
    # the read endpoints need the token only when the settings say so (and the
    # OpenAPI document says which); the mutating ones always do
    read = AUTH if settings.api_read_requires_token else []
    for router in (status.router, vehicles.router, missions.router, events.router):
        app.include_router(router, dependencies=read)
    app.add_middleware(BodySizeLimit, max_bytes=settings.api_max_body_bytes)
    return app
