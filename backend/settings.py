"""Service settings: one class read from SHOCKLAB_* environment variables at startup."""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Annotated

from pydantic import Field, SecretStr, ValidationInfo, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.engine import make_url

from models.vehicle import PACKAGE_DATA_DIR, ModelLibrary

SECRET_KEY_FILE = "secret_key"
# HS256 keys shorter than its 256-bit output can be brute-forced offline from one token.
SECRET_KEY_MIN_BYTES = 32
DATABASE_FILE = "shocklab.db"
QUEUE_FILE = "jobs-queue.db"
# Under the data directory: one directory of its own vehicle models per workshop.
WORKSHOP_MODELS_DIR = "workshop-models"


def _default_dashboard_dir() -> Path:
    """frontend/dist beside the source tree, else under the working directory (an image)."""
    beside_code = Path(__file__).resolve().parents[1] / "frontend" / "dist"
    return beside_code if beside_code.is_dir() else Path("frontend/dist").resolve()


class Settings(BaseSettings):
    """Everything the service reads from its environment; nothing else reads os.environ."""

    model_config = SettingsConfigDict(env_prefix="SHOCKLAB_", frozen=True, extra="ignore")

    data_dir: Path = Field(Path("./data"), description="embedded database, queue and secret key")
    database_url: Annotated[
        str,
        Field(
            validate_default=True,
            description="SQLAlchemy URL; empty selects the SQLite file in the data directory",
        ),
    ] = ""
    secret_key: SecretStr | None = Field(
        None, description="JWT signing key; generated into the data directory when not set"
    )
    max_upload_mb: int = Field(32, ge=1, le=4096, description="largest request body, MB")
    body_timeout_s: float = Field(
        30.0, gt=0, le=600, description="longest pause while a request body arrives (else 408)"
    )
    models_dir: Path | None = Field(None, description="extra vehicle model TOML files")
    token_ttl_minutes: int = Field(480, ge=1, le=60 * 24 * 31, description="user token lifetime")
    worker_threads: int = Field(
        1, ge=0, le=32, description="job worker threads inside `shocklab serve` (0: none)"
    )
    worker_processes: int = Field(
        0,
        ge=0,
        le=64,
        description="job worker processes `shocklab serve` starts, each with `worker_threads` "
        "threads (0: one per core)",
    )
    worker_process: bool = Field(
        True,
        description="run the job worker of `shocklab serve` as a niced child process (no "
        "interpreter lock shared with the requests); false runs it as threads in the server",
    )
    migrate_on_start: bool = Field(True, description="upgrade the schema when the app starts")
    warm_up: bool = Field(
        True,
        description="compile the analysis (numba) when the app starts; /readyz answers 503 "
        "warming_up until it is done",
    )
    rig_port: int = Field(
        8090, ge=0, le=65535, description="port of the live 3D rig (viser); 0 turns it off"
    )
    rig_host: str = Field(
        "127.0.0.1",
        description="address of the live 3D rig: viser has no authentication, keep it on "
        "loopback or behind an authenticating proxy",
    )
    dashboard_origin: str | None = Field(
        None,
        pattern=r"^https?://[A-Za-z0-9.\[\]:-]+$",
        description="the dashboard's origin as browsers see it behind a proxy (e.g. "
        "https://shocklab.workshop.lan): the live rig accepts websockets from its own origin "
        "and this one only",
    )
    dashboard_dir: Path | None = Field(
        default_factory=_default_dashboard_dir,
        description="the built dashboard (frontend/dist), served at / when the directory exists",
    )

    @field_validator("data_dir")
    @classmethod
    def _absolute_data_dir(cls, value: Path) -> Path:
        # Resolved once, so a later chdir cannot move the database.
        return value.expanduser().resolve()

    @field_validator("database_url")
    @classmethod
    def _database_url(cls, value: str, info: ValidationInfo) -> str:
        if not value:
            return f"sqlite:///{info.data['data_dir'] / DATABASE_FILE}"
        url = make_url(value)
        if url.drivername in ("postgresql", "postgres"):
            # psycopg 3 is the driver we ship; SQLAlchemy's bare default would be psycopg2.
            return url.set(drivername="postgresql+psycopg").render_as_string(hide_password=False)
        if url.drivername not in ("sqlite", "sqlite+pysqlite", "postgresql+psycopg"):
            raise ValueError(f"unsupported database {url.drivername!r}: use sqlite or postgresql")
        if url.drivername.startswith("sqlite") and url.database in (None, "", ":memory:"):
            raise ValueError("the SQLite database must be a file")
        return value

    @field_validator("secret_key")
    @classmethod
    def _long_secret_key(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None and len(value.get_secret_value().encode()) < SECRET_KEY_MIN_BYTES:
            raise ValueError(
                f"the secret key needs at least {SECRET_KEY_MIN_BYTES} bytes, e.g. "
                "`python -c 'import secrets; print(secrets.token_urlsafe(48))'`"
            )
        return value

    @field_validator("models_dir")
    @classmethod
    def _models_dir_exists(cls, value: Path | None) -> Path | None:
        # A mistyped directory would otherwise just hide the workshop's own models.
        if value is not None and not value.is_dir():
            raise ValueError(f"{value} is not a directory")
        return value

    @property
    def is_sqlite(self) -> bool:
        """Whether the embedded SQLite database is selected."""
        return self.database_url.startswith("sqlite")

    @property
    def max_upload_bytes(self) -> int:
        """The request body limit in bytes."""
        return self.max_upload_mb * 1024 * 1024

    def model_library(self, workshop_id: int | None = None) -> ModelLibrary:
        """The vehicle models: shipped, then `models_dir`, then the workshop's own.

        A workshop's own models (its discrepancy runs' enlarged models) live in a
        directory of the data directory that no other workshop's library searches.
        """
        shared = (
            (PACKAGE_DATA_DIR,) if self.models_dir is None else (PACKAGE_DATA_DIR, self.models_dir)
        )
        own = (
            None if workshop_id is None else self.data_dir / WORKSHOP_MODELS_DIR / str(workshop_id)
        )
        return ModelLibrary(shared, own)

    def as_environment(self) -> dict[str, str]:
        """These settings as SHOCKLAB_* variables, for a child process (unset ones left out)."""
        env: dict[str, str] = {}
        for name, value in self:
            if value is None:
                continue
            if isinstance(value, SecretStr):
                value = value.get_secret_value()
            elif isinstance(value, bool):
                value = "true" if value else "false"
            env[f"SHOCKLAB_{name.upper()}"] = str(value)
        return env

    def ensure_data_dir(self) -> Path:
        """The data directory, created if missing, owner-only (0700) either way."""
        self.data_dir.mkdir(mode=0o700, parents=True, exist_ok=True)
        if self.data_dir.stat().st_uid == os.geteuid():
            # One made earlier (or by hand, with the umask's 0755) is tightened too; a
            # directory of another owner (a mounted volume) is theirs to set.
            self.data_dir.chmod(0o700)
        return self.data_dir

    def signing_key(self) -> str:
        """The configured secret key, or the one generated once into the data directory."""
        if self.secret_key is not None:
            return self.secret_key.get_secret_value()
        path = self.ensure_data_dir() / SECRET_KEY_FILE
        if not path.exists():
            # Written aside and linked into place: a process starting at the same moment
            # either wins the link or reads the complete key of the one that did.
            tmp = path.with_name(f".{SECRET_KEY_FILE}.{secrets.token_hex(8)}")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w", encoding="ascii") as f:
                f.write(secrets.token_urlsafe(48))
            try:
                os.link(tmp, path)
            except FileExistsError:
                pass
            finally:
                tmp.unlink()
        return path.read_text(encoding="ascii").strip()
