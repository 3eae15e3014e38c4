"""A /rank request answered on the core: resolve its configuration, rank, shape the response."""

from __future__ import annotations

from schemas import SceneConfig
from schemas.learning import RankedSequenceOut, RankRequest, RankResponse, SampledConfiguration, StoredConfiguration
from services.dataset.store import DatasetStore
from services.learning.ranking import Ranker, Ranking

Given = SampledConfiguration | StoredConfiguration | SceneConfig | str


def configuration_of(store: DatasetStore, given: Given) -> SceneConfig:
    if isinstance(given, SceneConfig):
        return given
    if isinstance(given, SampledConfiguration):
        from services.scenes.sampling import sample

        return sample(given.family, given.seed)
    cid = given.id if isinstance(given, StoredConfiguration) else given
    return store.get_configuration(cid).scene_config()


def response_of(ranking: Ranking) -> RankResponse:
    return RankResponse(
        model_version=ranking.model_version,
        scope=ranking.scope,
        configuration_id=ranking.configuration_id,
        enumerated=ranking.enumerated,
        space_size=ranking.space_size,
        ranked=[
            RankedSequenceOut(rank=i, sequence=r.sequence, predicted_makespan=round(r.predicted_makespan, 3))
            for i, r in enumerate(ranking.ranked)
        ],
    )


def answer(ranker: Ranker, request: RankRequest) -> RankResponse:
    scene = configuration_of(ranker.store, request.configuration)
    ranking = ranker.rank(
        scene, request.sequences, request.scope, request.candidates, version=request.model_version
    )
    return response_of(ranking)
