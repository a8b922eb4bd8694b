"""Process settings of a planner shard (environment prefix ``SHARD_``): the Zenoh
fields of ``ZenohSettings`` (``SHARD_NAMESPACE``, ``SHARD_MODE``,
``SHARD_CONNECT``, ``SHARD_ZENOH_CONFIG``, ...)."""

from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol.settings import ZenohSettings


class ShardSettings(BaseSettings, ZenohSettings):
    model_config = SettingsConfigDict(env_prefix="SHARD_", frozen=True)
