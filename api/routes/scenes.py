"""``/scenes``: store a configuration (inline SceneConfig, or sampled from family and seed) and read it."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Response
from pydantic import ValidationError

from api.deps import StoreDep, TokenDep
from api.models import SampleRequest, SceneCreated
from retamp.errors import InfeasibleSceneError
from schemas import SceneConfig
from schemas.records import ConfigurationRecord

router = APIRouter(tags=["scenes"])

SCENE_BODY = Body(
    description="a SceneConfig, or {\"family\", \"seed\"[, \"robots\", \"objects\"]} to sample one",
    openapi_examples={
        "sample": {"summary": "sample a scene", "value": {"family": "husky", "seed": 1}},
    },
)


def checked(scene: SceneConfig) -> SceneConfig:
    """``scene`` when it is feasible; refused with every reason otherwise."""
    from services.scenes.feasibility import check

    report = check(scene)
    if not report.ok:
        raise InfeasibleSceneError(report.reasons)
    return scene


@router.post("/scenes", status_code=201, dependencies=[TokenDep], response_model=SceneCreated)
def create_scene(payload: Annotated[dict[str, Any], SCENE_BODY], store: StoreDep, response: Response) -> SceneCreated:
    """Store a feasible configuration; an inline scene is checked first and refused with its reasons."""
    from services.scenes.sampling import sample

    if isinstance(payload.get("robots"), list) or isinstance(payload.get("objects"), list):
        scene = checked(SceneConfig.model_validate(payload))
    else:
        try:
            request = SampleRequest.model_validate(payload)
        except ValidationError:
            if "family" not in payload:
                SceneConfig.model_validate(payload)  # say what a scene lacks
            raise
        overrides = {k: v for k, v in (("robots", request.robots), ("objects", request.objects)) if v is not None}
        scene = sample(request.family, request.seed, **overrides)
    record = ConfigurationRecord.from_scene(scene)
    created = not store.index.existing(ConfigurationRecord, [record.configuration_id])
    store.write_unit([record], [])
    if not created:
        response.status_code = 200
    return SceneCreated(
        id=record.configuration_id, scene_id=record.configuration_id, family=record.family,
        n_robots=record.n_robots, n_objects=record.n_objects, created=created,
    )


@router.get("/scenes/{scene_id}", response_model=ConfigurationRecord)
def get_scene(scene_id: str, store: StoreDep) -> ConfigurationRecord:
    """A stored configuration with its scene (JSON text in ``scene``)."""
    return store.get_configuration(scene_id)
