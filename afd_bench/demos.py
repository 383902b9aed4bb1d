"""Demonstrations: one row per sample (teacher state -> action), with its metadata.

Columns: ``teacher, episode, step, <feature columns>, action`` and, where known, ``reward``
and the per-episode ``success``.  Metadata: domain, feature names, cardinalities, action
names.  Files are CSV (metadata on a first ``# afd-bench: {json}`` comment line; optional) or
Parquet (metadata in the schema).  Reading validates every cell and raises a
``DemonstrationsError`` naming the file, the data row (1-based) and the column.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from afd_bench.errors import DemonstrationsError

META_PREFIX = "# afd-bench: "
PARQUET_KEY = b"afd_bench"
REQUIRED = ("teacher", "episode", "step", "action")
OPTIONAL = ("reward", "success")


@dataclass
class Demonstrations:
    """A validated demonstrations table with its metadata."""

    table: pd.DataFrame
    feature_names: tuple[str, ...]
    cardinalities: tuple[int, ...]
    action_names: tuple[str, ...]
    domain: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    #: whether cardinalities and action names were recorded (False: inferred from the values)
    described: bool = True

    # -- views used by selectors and solvers -------------------------------------------
    @property
    def X(self) -> np.ndarray:
        """Integer-coded features, one row per sample."""
        return self.table.loc[:, list(self.feature_names)].to_numpy(dtype=np.int64)

    @property
    def features_frame(self) -> pd.DataFrame:
        """The feature columns as an int64 DataFrame (selectors keep the names)."""
        return self.table.loc[:, list(self.feature_names)].astype(np.int64)

    @property
    def y(self) -> np.ndarray:
        """The action index of each sample."""
        return self.table["action"].to_numpy(dtype=np.int64)

    @property
    def teachers(self) -> np.ndarray:
        """Teacher name of each sample (the ``groups`` of voting selectors)."""
        return self.table["teacher"].astype(str).to_numpy()

    @property
    def episode_ids(self) -> np.ndarray:
        """One integer per (teacher, episode): the groups for episode-wise cross-validation."""
        keys = self.table["teacher"].astype(str) + "\x00" + self.table["episode"].astype(str)
        return pd.factorize(keys)[0]

    @property
    def n_episodes(self) -> int:
        return int(self.table.groupby(["teacher", "episode"], sort=False).ngroups)

    def __len__(self) -> int:
        return len(self.table)

    def metadata(self) -> dict[str, Any]:
        return {"domain": self.domain, "feature_names": list(self.feature_names),
                "cardinalities": [int(c) for c in self.cardinalities],
                "action_names": list(self.action_names), "info": self.info}

    def with_table(self, table: pd.DataFrame) -> Demonstrations:
        return Demonstrations(table.reset_index(drop=True), self.feature_names,
                              self.cardinalities, self.action_names, self.domain,
                              dict(self.info), self.described)

    # -- the paper's filters -------------------------------------------------------------
    def successful(self) -> Demonstrations:
        """Only the samples of episodes that succeeded (unchanged if success is unknown)."""
        if "success" not in self.table or self.table["success"].isna().all():
            return self
        return self.with_table(self.table[self.table["success"].fillna(False).astype(bool)])

    def drop_idle(self, idle_action: int | None, keep: int | None = None) -> Demonstrations:
        """Drop redundant idle samples: the teacher pressed nothing while thinking or pausing.

        An ``idle_action`` sample is redundant when its features equal those of the previous
        sample of the same episode (nothing changed while the teacher waited) or, with
        ``keep``, when it comes after the first ``keep`` samples of a run of idle samples:
        in a domain whose state changes every step (moving traffic) the screen never
        repeats, so a pause is recognised by its length -- waiting longer than a reaction
        time repeats the decision to wait.  Runs are counted within an episode.
        """
        if idle_action is None or len(self.table) == 0:
            return self
        if keep is not None and (not isinstance(keep, int | np.integer) or keep < 1):
            raise ValueError(f"keep must be None or an integer >= 1, got {keep!r}")
        t = self.table
        feats = t.loc[:, list(self.feature_names)].to_numpy()
        teacher, episode = t["teacher"].to_numpy(), t["episode"].to_numpy()
        same_ep = np.concatenate([[False], (teacher[1:] == teacher[:-1])
                                  & (episode[1:] == episode[:-1])])
        idle = t["action"].to_numpy() == idle_action
        same_state = np.concatenate([[False], (feats[1:] == feats[:-1]).all(axis=1)])
        redundant = idle & same_ep & same_state
        if keep is not None and idle.any():
            # position of each idle sample in its run: count since the last run start
            starts = idle & ~(same_ep & np.concatenate([[False], idle[:-1]]))
            run_id = np.cumsum(starts)
            first = np.flatnonzero(starts)
            pos = np.arange(len(t)) - first[np.maximum(run_id - 1, 0)] + 1
            redundant |= idle & (pos > keep)
        return self.with_table(t[~redundant])

    def filtered_for(self, domain: Any, keep: str | None = None,
                     drop_idle: bool | None = None) -> Demonstrations:
        """Apply a demo set's filters; record the samples and episodes before and after each.

        ``keep``: ``"successful"`` keeps only the episodes that succeeded, ``"all"`` keeps
        every episode; the default (None) is ``"successful"`` where ``domain`` reports a
        success rate (as the paper did on Frogger) and ``"all"`` otherwise -- a won hand of
        Blackjack is not a better demonstration of its return.  ``drop_idle`` (default True)
        drops redundant idle samples as ``drop_idle`` describes, with the domain's
        ``idle_action`` and ``idle_keep``.  ``domain`` is a class, an instance or None.  The
        counts go to ``info["filters"]`` (see ``filter_counts``).
        """
        keep = default_keep(domain) if keep is None else keep
        if keep not in KEEP:
            raise ValueError(f"keep must be one of {', '.join(KEEP)}, got {keep!r}")
        drop_idle = True if drop_idle is None else bool(drop_idle)
        steps = [_count("recorded", self)]
        out = self
        if keep == "successful":
            out = out.successful()
            steps.append(_count("successful episodes", out))
        if drop_idle:
            out = out.drop_idle(getattr(domain, "idle_action", None),
                                getattr(domain, "idle_keep", None))
            steps.append(_count("without redundant idle samples", out))
        out = out.with_table(out.table)
        out.info["filters"] = {"keep": keep, "drop_idle": drop_idle, "steps": steps}
        return out

    def filter_counts(self) -> list[dict[str, Any]]:
        """Samples and episodes at each filter step (``filtered_for``); empty if unfiltered."""
        return list(self.info.get("filters", {}).get("steps", []))

    def bind(self, domain: Any, source: str = "the demonstrations") -> Demonstrations:
        """These demonstrations as ``domain`` (an instance) sees them, or a clear error.

        Features are matched by name, not position (columns are put in the domain's order);
        cardinalities recorded in the file must equal the domain's and every value must lie
        in the domain's range; recorded action names must equal the domain's, and action
        codes must be valid.  Raises ``DemonstrationsError`` naming both sides.
        """
        want = [str(n) for n in domain.feature_names]
        have = list(self.feature_names)
        domain_id = domain_name(domain)
        if set(want) != set(have):
            theirs = f" (domain {self.domain})" if self.domain else ""
            raise DemonstrationsError(
                source, f"has features {_names(have)}{theirs}; domain {domain_id} has "
                        f"{_names(want)}")
        cards = dict(zip(have, self.cardinalities, strict=True))
        recorded = self.described
        for name, card in zip(want, domain.cardinalities, strict=True):
            top = int(self.table[name].max()) if len(self.table) else -1
            if recorded and cards[name] != int(card):
                raise DemonstrationsError(
                    source, f"feature {name!r} has {cards[name]} values in the file but "
                            f"{int(card)} in domain {domain_id}", column=name)
            if top >= int(card):
                raise DemonstrationsError(
                    source, f"feature {name!r} takes the value {top}, outside domain "
                            f"{domain_id}'s range 0..{int(card) - 1}", column=name)
        actions = [str(a) for a in domain.action_names]
        if self.action_names and recorded and list(self.action_names) != actions:
            raise DemonstrationsError(
                source, f"has actions {_names(list(self.action_names))}; domain {domain_id} "
                        f"has {_names(actions)}", column="action")
        top_action = int(self.table["action"].max()) if len(self.table) else -1
        if top_action >= len(actions):
            raise DemonstrationsError(
                source, f"action code {top_action} is outside domain {domain_id}'s "
                        f"{len(actions)} actions ({_names(actions)})", column="action")
        table = self.table.loc[:, [*self.table.columns[:3], *want,
                                   *[c for c in self.table.columns[3:] if c not in want]]]
        return Demonstrations(table.reset_index(drop=True), tuple(want),
                              tuple(int(c) for c in domain.cardinalities), tuple(actions),
                              self.domain or domain_id, dict(self.info))

    def select_teachers(self, names: Sequence[str]) -> Demonstrations:
        return self.with_table(self.table[self.table["teacher"].astype(str).isin(list(names))])

    def first_episodes(self, k: int) -> Demonstrations:
        """The first ``k`` episodes of each teacher, in recorded order."""
        t = self.table
        rank = t.groupby("teacher", sort=False)["episode"].rank(method="dense")
        return self.with_table(t[rank <= k])

    def teacher_scores(self, metric: str) -> dict[str, float]:
        """Each teacher's measured figure over its episodes: mean return or success rate."""
        per_ep = self.table.groupby(["teacher", "episode"], sort=False)
        if metric == "success_rate" and "success" in self.table:
            scores = per_ep["success"].first().astype(float).groupby(level=0, sort=False).mean()
        else:
            scores = per_ep["reward"].sum().groupby(level=0, sort=False).mean()
        return {str(k): float(v) for k, v in scores.items()}

    # -- I/O ---------------------------------------------------------------------------------
    def write(self, path: str | Path) -> Path:
        """Write CSV or Parquet by the file's extension; the write is atomic."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        meta = json.dumps(self.metadata())
        suffix = path.suffix.lower()
        if suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            tbl = pa.Table.from_pandas(self.table, preserve_index=False)
            tbl = tbl.replace_schema_metadata({**(tbl.schema.metadata or {}),
                                               PARQUET_KEY: meta.encode()})
            pq.write_table(tbl, tmp)
        elif suffix == ".csv":
            with open(tmp, "w", newline="") as fh:
                fh.write(META_PREFIX + meta + "\n")
                self.table.to_csv(fh, index=False)
        else:
            raise DemonstrationsError(path, "unknown file type; use .csv or .parquet")
        tmp.replace(path)
        return path


KEEP = ("successful", "all")


def default_keep(domain: Any) -> str:
    """``"successful"`` where ``domain`` reports a success rate, else ``"all"``."""
    return "successful" if getattr(domain, "metric", None) == "success_rate" else "all"


def domain_name(domain: Any) -> str:
    """The name a domain is spelled with in specs and files (``gym:Taxi-v4``, ``pong``)."""
    spec = getattr(domain, "spec_name", None)
    return str(spec() if callable(spec) else getattr(domain, "name", "") or "?")


def _count(step: str, demos: Demonstrations) -> dict[str, Any]:
    return {"step": step, "samples": len(demos), "episodes": demos.n_episodes}


def _names(names: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "") if names \
        else "(none)"


def _read_raw(path: Path) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    if not path.exists():
        raise DemonstrationsError(path, "no such file")
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        try:
            tbl = pq.read_table(path)
        except Exception as exc:
            raise DemonstrationsError(path, f"not a readable Parquet file ({exc})") from None
        raw = (tbl.schema.metadata or {}).get(PARQUET_KEY)
        meta = None
        if raw:
            try:
                meta = json.loads(raw)
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise DemonstrationsError(path, "the afd_bench metadata in the Parquet schema "
                                          f"is not valid JSON ({exc})") from None
        return tbl.to_pandas(), _check_meta(path, meta)
    if suffix == ".csv":
        try:
            with open(path, encoding="utf-8") as fh:
                first = fh.readline()
        except UnicodeDecodeError:
            raise DemonstrationsError(path, "not a text CSV file") from None
        meta = None
        skip = 0
        if first.startswith(META_PREFIX):
            try:
                meta = json.loads(first[len(META_PREFIX):])
            except json.JSONDecodeError as exc:
                raise DemonstrationsError(
                    path, f"bad metadata line: line 1 after {META_PREFIX.strip()!r} is not "
                          f"valid JSON ({exc.msg} at character {exc.pos + len(META_PREFIX) + 1})"
                ) from None
            meta = _check_meta(path, meta)
            skip = 1
        try:
            df = pd.read_csv(path, skiprows=skip, dtype=str, keep_default_na=False)
        except pd.errors.EmptyDataError:
            raise DemonstrationsError(path, "the file is empty (no header, no samples)") from None
        except pd.errors.ParserError as exc:
            raise DemonstrationsError(path, f"not valid CSV: {str(exc).strip()}") from None
        except UnicodeDecodeError:
            raise DemonstrationsError(path, "not a text CSV file (it is not UTF-8 text)") from None
        return df, meta
    raise DemonstrationsError(path, "unknown file type; use .csv or .parquet")


def _check_meta(path: Path, meta: Any) -> dict[str, Any] | None:
    """Validate a file's metadata: names, cardinalities and actions that fit together."""
    if meta is None:
        return None

    def bad(message: str) -> DemonstrationsError:
        return DemonstrationsError(path, f"bad metadata: {message}")

    if not isinstance(meta, dict):
        raise bad(f"expected a JSON object, got {type(meta).__name__}")
    for key in ("feature_names", "cardinalities", "action_names"):
        if not isinstance(meta.get(key), list):
            raise bad(f"{key!r} must be a list")
    names, cards = meta["feature_names"], meta["cardinalities"]
    if not all(isinstance(n, str) and n for n in names):
        raise bad("'feature_names' must be non-empty strings")
    if len(set(names)) != len(names):
        raise bad("'feature_names' has a repeated name")
    if not all(isinstance(c, int) and not isinstance(c, bool) and c >= 1 for c in cards):
        raise bad(f"'cardinalities' must be positive integers, got {cards}")
    if len(cards) != len(names):
        raise bad(f"{len(names)} feature_names but {len(cards)} cardinalities")
    if not all(isinstance(a, str) for a in meta["action_names"]):
        raise bad("'action_names' must be strings")
    for key, kind in (("value_labels", dict), ("info", dict), ("domain", str)):
        if key in meta and not isinstance(meta[key], kind):
            raise bad(f"{key!r} must be a {'JSON object' if kind is dict else 'string'}")
    return meta


def _codes(path: Path, col: pd.Series, name: str, labels: Sequence[str] | None,
           card: int | None) -> np.ndarray:
    """Integer codes of a column, with an error naming the first bad row."""
    text = _is_text(col)
    s = col.astype(str).str.strip() if text else col
    values = pd.to_numeric(s, errors="coerce")
    if labels is not None and text:
        lookup = {lab: i for i, lab in enumerate(labels)}
        mapped = s.map(lookup)
        values = values.where(values.notna(), mapped)
    bad = values.isna() | (values != np.floor(values))
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise DemonstrationsError(path, f"value {col.iloc[i]!r} is not an integer code"
                                  + (f" or one of {list(labels)}" if labels else ""),
                                  row=i + 1, column=name)
    ints = values.to_numpy(dtype=np.int64)
    if card is not None:
        out = (ints < 0) | (ints >= card)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise DemonstrationsError(path, f"value {ints[i]} is outside the feature's range "
                                      f"0..{card - 1}", row=i + 1, column=name)
    return ints


def read_demos(path: str | Path, domain: Any = None) -> Demonstrations:
    """Read and validate a demonstrations file (CSV or Parquet).

    Feature names, cardinalities and action names come from the file's metadata, else they
    are inferred: every column not in ``teacher, episode, step, action, reward, success`` is
    a feature whose cardinality is its largest value plus one.  With ``domain`` (a Domain
    instance) the result is bound to it (``Demonstrations.bind``): features matched by name,
    cardinalities and actions checked, a mismatch a ``DemonstrationsError`` naming both sides.
    """
    path = Path(path)
    df, meta = _read_raw(path)
    if len(df.columns) == 0 or len(df) == 0:
        raise DemonstrationsError(path, "the file has no samples")
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise DemonstrationsError(path, f"missing required column(s) {', '.join(missing)}",
                                  row=None, column=missing[0])
    columns = [c for c in df.columns if c not in REQUIRED + OPTIONAL]
    value_labels = dict(getattr(domain, "value_labels", {}) or {})
    if meta is not None:
        names = [str(n) for n in meta["feature_names"]]
        cards: list[int | None] = [int(c) for c in meta["cardinalities"]]
        actions = [str(a) for a in meta["action_names"]]
        value_labels.update(meta.get("value_labels", {}))
        unknown = [c for c in columns if c not in names]
        if unknown:
            raise DemonstrationsError(path, f"unknown feature {unknown[0]!r}"
                                      f" (the {meta.get('domain') or 'file'}'s features are "
                                      f"{', '.join(names[:8])}{', ...' if len(names) > 8 else ''})",
                                      column=unknown[0])
        absent = [n for n in names if n not in columns]
        if absent:
            raise DemonstrationsError(path, f"missing feature column {absent[0]!r}",
                                      column=absent[0])
    else:
        # no metadata: the columns are matched to the domain by name (``bind``); its action
        # names decode an action column written as text
        names, cards = [str(c) for c in columns], [None] * len(columns)
        actions = [str(a) for a in getattr(domain, "action_names", ())]
    out = pd.DataFrame({"teacher": df["teacher"].astype(str)})
    for c in ("episode", "step"):
        out[c] = _codes(path, df[c], c, None, None)
    feats = {}
    for n, card in zip(names, cards, strict=True):
        feats[n] = _codes(path, df[n], n, value_labels.get(n), card)
    out = pd.concat([out, pd.DataFrame(feats, index=out.index)], axis=1)
    act = _codes(path, df["action"], "action", actions or None, len(actions) or None)
    out["action"] = act
    if "reward" in df:
        r = pd.to_numeric(df["reward"], errors="coerce")
        bad = r.isna() & (df["reward"].astype(str).str.strip() != "")
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise DemonstrationsError(path, f"reward {df['reward'].iloc[i]!r} is not a number",
                                      row=i + 1, column="reward")
        out["reward"] = r.astype(float)
    if "success" in df:
        out["success"] = _parse_success(path, df["success"])
    if meta is None:
        cards = [int(out[n].max()) + 1 for n in names]
        actions = actions or [str(a) for a in range(int(act.max()) + 1)]
    demos = Demonstrations(out, tuple(names), tuple(int(c) for c in cards),  # type: ignore[arg-type]
                           tuple(actions), str((meta or {}).get("domain", "")),
                           dict((meta or {}).get("info", {})), described=meta is not None)
    return demos if domain is None else demos.bind(domain, str(path))


def _is_text(col: pd.Series) -> bool:
    """Object or string dtype (pandas 3 reads CSV text as ``str``, not ``object``)."""
    return col.dtype == object or pd.api.types.is_string_dtype(col.dtype)


def _parse_success(path: Path, col: pd.Series) -> pd.Series:
    if col.dtype == bool:
        return col.astype(object)
    col = col.astype(object).where(col.notna(), "")  # a null (Parquet) is an unknown outcome
    lookup = {"true": True, "1": True, "1.0": True, "false": False, "0": False, "0.0": False,
              "": None, "nan": None, "none": None}
    text = col.astype(str).str.strip().str.lower()
    bad = ~text.isin(list(lookup))
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise DemonstrationsError(path, f"success {col.iloc[i]!r} is not true/false",
                                  row=i + 1, column="success")
    return text.map(lookup).astype(object)


def record_demos(domain_factory: Callable[[], Any], teachers: Sequence[Any],
                 episodes: int | None, seed: np.random.SeedSequence) -> Demonstrations:
    """Let each teacher play ``episodes`` games and record every sample.

    With ``episodes=None`` each teacher plays its own session, ``teacher.params["episodes"]``
    games (20 if it has none): people fit different numbers of games into the same time.
    Teacher ``i`` plays from its own child of ``seed``, so adding a teacher does not change
    the others' games.
    """
    env = domain_factory()
    rows: list[tuple] = []
    feats: list[np.ndarray] = []
    for ti, teacher in enumerate(teachers):
        tseed = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, ti))
        rng = np.random.default_rng(tseed)
        n_games = int(teacher.params.get("episodes", 20)) if episodes is None else int(episodes)
        for ep in range(n_games):
            obs, info = env.reset(seed=int(rng.integers(2**31)))
            agent = teacher.start(env, rng)
            start = len(rows)
            step = 0
            while True:
                a = int(agent.act(obs))
                nobs, r, terminated, truncated, info = env.step(a)
                rows.append((teacher.name, ep, step, a, float(r)))
                feats.append(np.asarray(obs, dtype=np.int64))
                obs, step = nobs, step + 1
                if terminated or truncated:
                    break
            succ = info.get("success") if env.metric == "success_rate" else None
            rows[start:] = [(*row, succ) for row in rows[start:]]
    table = pd.DataFrame(rows, columns=["teacher", "episode", "step", "action", "reward",
                                        "success"])
    fx = pd.DataFrame(np.vstack(feats) if feats else np.zeros((0, len(env.feature_names))),
                      columns=list(env.feature_names)).astype(np.int64)
    table = pd.concat([table[["teacher", "episode", "step"]], fx,
                       table[["action", "reward", "success"]]], axis=1)
    return Demonstrations(table, tuple(env.feature_names), tuple(env.cardinalities),
                          tuple(env.action_names), domain_name(env),
                          {"teachers": [t.to_json() for t in teachers]})
