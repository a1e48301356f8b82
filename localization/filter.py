"""The coarse localizer: a particle filter over (x, y, yaw, level) constrained to the map.

Motion comes from odometry deltas (with scale, lateral and heading-drift noise), the
map prior weighs down particles off the walkable corridors (rasterized once, see
`grid.py`), coarse GPS-like fixes are gated against the cloud (outliers rejected),
level changes come from the planner's elevator / stairs legs, and a lost filter
(consistent fixes far from the cloud, or a cloud that left the corridors) is widened
and re-seeded from the latest fix or the route.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from localization import recovery
from localization.config import LocalizationError, LocalizerConfig
from localization.estimate import PoseEstimate, summarize
from localization.grid import MapGrid, grid_for

log = logging.getLogger(__name__)

TWO_PI = 2.0 * math.pi


def wrap(a):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


def _finite(*values) -> bool:
    return all(isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) for v in values)


class Localizer:
    """Particle filter on a CampusMap. Feed it `predict` (odometry) and `update_fix`; read `estimate()`.

    Stream inputs never raise: a bad sample returns False, is logged with its reason,
    counted in `stats` and left out (the estimate is untouched). Caller errors (unknown
    level, non-finite reset pose) raise LocalizationError.
    """

    def __init__(
        self, campus_map, config: LocalizerConfig | None = None, seed: int = 0, grid: MapGrid | None = None
    ) -> None:
        self.map = campus_map
        self.cfg = config if config is not None else LocalizerConfig()
        if not isinstance(self.cfg, LocalizerConfig):
            raise LocalizationError(f"config must be a LocalizerConfig, got {type(self.cfg).__name__}")
        self.grid = (
            grid if grid is not None else grid_for(campus_map, self.cfg.grid_resolution_m, self.cfg.grid_margin_m)
        )
        self.levels = self.grid.levels
        self.rng = np.random.default_rng(seed)
        n = self.cfg.num_particles
        self.px = np.zeros(n)
        self.py = np.zeros(n)
        self.pyaw = np.zeros(n)
        self.plev = np.zeros(n, dtype=np.int64)
        self.pscale = np.ones(n)
        self.pdrift = np.zeros(n)
        self.pgroup = np.zeros(n, dtype=np.int64)  # which injection each particle descends from
        self._group_id = 0
        self.w = np.full(n, 1.0 / n)
        self.initialized = False
        self.lost = False
        self.last_rejection: str | None = None
        self.stats = {
            k: 0
            for k in (
                "odom",
                "odom_rejected",
                "fix_accepted",
                "fix_gated",
                "fix_offmap_reseeds",
                "fix_rejected",
                "resamples",
                "reseeds",
                "widen",
            )
        }
        self._stamp = -math.inf
        self._odom_stamp = -math.inf
        self._fix_stamp = -math.inf
        self._travel = 0.0
        self._low_map_travel = 0.0
        self._consistency = 1.0
        self._transition: tuple[int, int] | None = None
        self._last_fix: tuple[float, float, float, float, float] | None = None  # x, y, sigma, stamp, travel
        self._route: np.ndarray | None = None
        self._cache: PoseEstimate | None = None

    # ------------------------------------------------------------ set-up
    def level_index(self, level: float) -> int:
        """Index of a map level; LocalizationError naming the valid levels otherwise."""
        if _finite(level) and float(level) in self.grid.level_index:
            return self.grid.level_index[float(level)]
        raise LocalizationError(f"unknown level {level!r}; the map's levels are {list(self.levels)}")

    def reset(
        self,
        x: float,
        y: float,
        yaw: float,
        level: float,
        sigma_xy: float = 1.0,
        sigma_yaw: float = 0.2,
        stamp: float = 0.0,
    ) -> None:
        """Seed a Gaussian cloud around a known pose (sigmas in m and rad)."""
        if not _finite(x, y, yaw, sigma_xy, sigma_yaw, stamp) or sigma_xy < 0 or sigma_yaw < 0:
            raise LocalizationError(
                f"reset needs finite x, y, yaw, stamp and sigmas >= 0, got x={x!r} y={y!r} yaw={yaw!r} "
                f"sigma_xy={sigma_xy!r} sigma_yaw={sigma_yaw!r} stamp={stamp!r}"
            )
        li = self.level_index(level)
        n = self.cfg.num_particles
        self.px = x + self.rng.normal(0.0, sigma_xy, n)
        self.py = y + self.rng.normal(0.0, sigma_xy, n)
        self.pyaw = wrap(yaw + self.rng.normal(0.0, sigma_yaw, n))
        self.plev = np.full(n, li, dtype=np.int64)
        self.w = np.full(n, 1.0 / n)
        self._start(stamp)
        self._apply_map_prior(1.0)

    def reset_global(self, level: float | None = None, stamp: float = 0.0) -> None:
        """Seed uniformly over the walkable area of one level (or of all levels), any heading."""
        if not _finite(stamp):
            raise LocalizationError(f"reset_global needs a finite stamp, got {stamp!r}")
        idx = [self.level_index(level)] if level is not None else list(range(len(self.levels)))
        cells = [(li, *self.grid.walkable_cells(li)) for li in idx]
        lev = np.concatenate([np.full(len(cx), li) for li, cx, _ in cells])
        cx = np.concatenate([c[1] for c in cells])
        cy = np.concatenate([c[2] for c in cells])
        if cx.size == 0:
            raise LocalizationError(f"no walkable area on level(s) {[self.levels[i] for i in idx]}")
        pick = self.rng.integers(0, cx.size, self.cfg.num_particles)
        jitter = self.rng.uniform(-0.5, 0.5, (2, pick.size)) * self.grid.res
        self.px, self.py = cx[pick] + jitter[0], cy[pick] + jitter[1]
        self.plev = lev[pick].astype(np.int64)
        self.pyaw = self.rng.uniform(-math.pi, math.pi, pick.size)
        self.w = np.full(pick.size, 1.0 / pick.size)
        self._start(stamp)
        self.lost = True

    def set_route(self, polyline) -> None:
        """The planned route [(x, y, level), ...]; used to re-seed when lost without fixes."""
        arr = np.asarray(polyline, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < 2 or not np.isfinite(arr).all():
            raise LocalizationError(f"route must be a list of >= 2 finite (x, y, level), got shape {arr.shape}")
        for lv in np.unique(arr[:, 2]):
            self.level_index(lv)
        self._route = arr

    def _seed_calibration(self, n: int) -> None:
        self.pscale = 1.0 + self.rng.normal(0.0, self.cfg.scale_prior_sigma, n)
        self.pdrift = self.rng.normal(0.0, self.cfg.drift_prior_sigma, n)

    def _start(self, stamp: float) -> None:
        self._last_fix = None
        self._seed_calibration(self.px.size)
        self.pgroup = np.zeros(self.px.size, dtype=np.int64)
        self.initialized = True
        self.lost = False
        self._stamp = self._odom_stamp = float(stamp)
        self._fix_stamp = -math.inf
        self._low_map_travel = 0.0
        self._transition = None
        self._cache = None

    def _reject(self, counter: str, reason: str) -> bool:
        self.stats[counter] += 1
        self.last_rejection = reason
        log.warning("localizer: %s", reason)
        return False

    # ------------------------------------------------------------ motion
    def predict(self, dx: float, dy: float, dyaw: float, stamp: float) -> bool:
        """Apply an odometry delta (m, m, rad) in the robot's previous body frame. False if rejected."""
        if not self.initialized:
            return self._reject("odom_rejected", "odometry before reset(): call reset() or reset_global()")
        if not _finite(dx, dy, dyaw):
            return self._reject("odom_rejected", f"non-finite odometry delta ({dx!r}, {dy!r}, {dyaw!r})")
        if not _finite(stamp) or stamp < self._odom_stamp:
            return self._reject(
                "odom_rejected", f"odometry stamp {stamp!r} goes backwards (last {self._odom_stamp:.3f})"
            )
        dist = math.hypot(dx, dy)
        if dist > self.cfg.max_odom_step_m or abs(dyaw) > self.cfg.max_odom_step_rad:
            return self._reject("odom_rejected", f"implausible odometry step {dist:.2f} m / {dyaw:.2f} rad")
        c, n, rng = self.cfg, self.px.size, self.rng
        if dist > 0:
            self.pscale += rng.normal(0.0, c.scale_walk_per_m * math.sqrt(dist), n)
            self.pdrift += rng.normal(0.0, c.drift_walk_per_m * math.sqrt(dist), n)
        scale = self.pscale * (1.0 + rng.normal(0.0, c.odom_scale_sigma, n))
        tx = dx * scale + rng.normal(0.0, c.odom_trans_floor_m + c.odom_lateral_sigma * abs(dy), n)
        ty = dy * scale + rng.normal(0.0, c.odom_trans_floor_m + c.odom_lateral_sigma * dist, n)
        rsig = c.odom_rot_sigma * abs(dyaw) + c.odom_yaw_drift_per_m * dist + c.odom_yaw_floor_rad
        cs, sn = np.cos(self.pyaw), np.sin(self.pyaw)
        self.px += cs * tx - sn * ty
        self.py += sn * tx + cs * ty
        self.pyaw = wrap(self.pyaw + dyaw + self.pdrift * dist + rng.normal(0.0, rsig, n))
        self._odom_stamp = self._stamp = max(self._stamp, float(stamp))
        self._travel += dist
        self.stats["odom"] += 1
        self._cache = None
        if dist > 0:
            self._apply_map_prior(min(1.0, dist / c.map_prior_ref_m), dist)
        return True

    def _apply_map_prior(self, strength: float, dist: float = 0.0) -> None:
        d = self.grid.off_distance(self.plev, self.px, self.py)
        if self._transition is not None:
            d = np.minimum(d, self.grid.off_distance(np.full_like(self.plev, self._transition[1]), self.px, self.py))
        lik = np.maximum(np.exp(-0.5 * (d / self.cfg.wall_sigma_m) ** 2), self.cfg.wall_floor)
        self._consistency = float(np.dot(self.w, lik))
        if self._consistency < self.cfg.lost_map_likelihood:
            self._low_map_travel += dist
        else:
            self._low_map_travel = 0.0
        self._reweight(lik**strength)
        if self._low_map_travel > self.cfg.lost_after_m and not self.lost:
            self._declare_lost(f"the cloud left the corridors for {self._low_map_travel:.1f} m")

    def _reweight(self, lik: np.ndarray) -> None:
        w = self.w * lik
        total = w.sum()
        if not math.isfinite(total) or total <= 0:
            log.warning("localizer: weights degenerate; keeping the previous weights")
            return
        self.w = w / total
        if 1.0 / np.dot(self.w, self.w) < self.cfg.resample_ess_frac * self.w.size:
            self._resample()

    def _resample(self) -> None:
        n = self.w.size
        positions = (self.rng.random() + np.arange(n)) / n
        idx = np.searchsorted(np.cumsum(self.w), positions)
        np.minimum(idx, n - 1, out=idx)
        # regularized resampling: jitter scaled to the cloud's spread per axis (capped), so that a
        # tight cloud keeps enough diversity to follow fixes that disagree with it
        c = self.cfg
        jx, jy = (
            min(
                max(c.roughen_xy_m, c.regularize_frac * math.sqrt(float(np.dot(self.w, (p - np.dot(self.w, p)) ** 2)))),
                c.regularize_max_m,
            )
            for p in (self.px, self.py)
        )
        self.px = self.px[idx] + self.rng.normal(0.0, jx, n)
        self.py = self.py[idx] + self.rng.normal(0.0, jy, n)
        self.pyaw = wrap(self.pyaw[idx] + self.rng.normal(0.0, self.cfg.roughen_yaw_rad, n))
        self.plev = self.plev[idx]
        self.pscale = self.pscale[idx]
        self.pdrift = self.pdrift[idx]
        self.pgroup = self.pgroup[idx]
        self.w = np.full(n, 1.0 / n)
        self.stats["resamples"] += 1

    # ------------------------------------------------------------- fixes
    def update_fix(self, x: float, y: float, sigma_m: float, stamp: float) -> bool:
        """Fuse a coarse position fix (map metres, 1-sigma m). False when gated out or rejected.

        A fix is gated out when less than `gate_min_support` of the weight lies within
        the chi-square gate of it; a gated fix still injects a small group of hypotheses
        around itself (sensor resetting), so that a kidnapped robot is found again by the
        next fixes while a lone outlier is forgotten at the next good fix.
        """
        c = self.cfg
        if not _finite(x, y, sigma_m, stamp):
            return self._reject("fix_rejected", f"non-finite fix ({x!r}, {y!r}, sigma {sigma_m!r}, {stamp!r})")
        if not 0 < sigma_m <= c.max_fix_sigma_m:
            return self._reject("fix_rejected", f"fix sigma {sigma_m!r} m outside (0, {c.max_fix_sigma_m}]")
        if stamp <= self._fix_stamp or stamp < self._stamp - c.max_fix_latency_s:
            return self._reject(
                "fix_rejected",
                f"fix stamp {stamp:.3f} goes backwards (last fix {self._fix_stamp:.3f}, last input {self._stamp:.3f})",
            )
        off = self.grid.off_distance_any(x, y)
        if off > c.max_fix_off_map_m:
            return self._reject("fix_rejected", f"fix ({x:.1f}, {y:.1f}) is {off:.0f} m off the map")
        self._fix_stamp = float(stamp)
        self._stamp = max(self._stamp, float(stamp))
        self._cache = None
        if not self.initialized:
            self._inject(x, y, sigma_m, 1.0, 1.0, "first fix before reset()")
            return True
        if self.lost:  # most of the cloud moves to the fix; the group of the last gated fix is spared (the
            # fix may be an outlier, and that group may hold the truth)
            self._inject(x, y, sigma_m, c.lost_inject_fraction, c.lost_inject_fraction, "lost")
            self.lost = False
            self._low_map_travel = 0.0
            self._last_fix = (float(x), float(y), float(sigma_m), float(stamp), self._travel)
            return True
        d2 = ((self.px - x) ** 2 + (self.py - y) ** 2) / sigma_m**2
        support = float(self.w[d2 <= c.gate_chi2].sum())
        if support < c.gate_min_support:
            self.stats["fix_gated"] += 1
            self.last_rejection = f"fix ({x:.1f}, {y:.1f}) gated out: {support:.3f} of the weight within the gate"
            log.info("localizer: %s", self.last_rejection)
            self._inject(x, y, sigma_m, c.inject_fraction, c.inject_weight, "gated fix")
            return False
        eps = c.fix_outlier_prob
        self._reweight((1.0 - eps) * np.exp(-0.5 * d2) + eps * math.exp(-0.5 * c.gate_chi2))
        if self._consistency < c.offmap_consistency:  # the cloud is off the corridors: re-seed part of it
            self.stats["fix_offmap_reseeds"] += 1
            self._inject(x, y, sigma_m, c.inject_fraction, c.offmap_weight, "fix while off the corridors")
            self._apply_map_prior(1.0)
        elif support < c.surprise_support:  # accepted by a tail of the cloud only: hedge with a new group
            self._inject(x, y, sigma_m, c.inject_fraction, c.surprise_weight, "surprising fix")
        self._last_fix = (float(x), float(y), float(sigma_m), float(stamp), self._travel)
        self.stats["fix_accepted"] += 1
        return True

    def _inject(self, x: float, y: float, sigma: float, fraction: float, weight: float, why: str) -> None:
        """Replace the lowest-weight `fraction` of particles by samples around a fix holding `weight`."""
        n = self.px.size
        k = n if fraction >= 1.0 else max(round(fraction * n), 1)
        li = self._mode_level() if self.initialized else 0
        if self._transition is not None:
            li = self._transition[1]
        sx, sy = recovery.sample_walkable(self.grid, self.rng, li, x, y, sigma * self.cfg.reseed_sigma_factor, k)
        lv = np.full(k, li, dtype=np.int64)
        yaw = recovery.corridor_yaw(self.grid, self.rng, lv, sx, sy, self.cfg.reseed_uniform_yaw)
        if k == n:
            idx = np.arange(n)
        else:  # the lowest weights, sparing the group of the previous injection (it may be the truth)
            spare = self.w + (self.pgroup == self._group_id) * 1.0
            idx = np.argpartition(spare, k)[:k]
        self._group_id += 1
        self.pgroup[idx] = self._group_id
        src = self.rng.integers(0, n, k)  # calibration states of random particles
        self.pscale[idx], self.pdrift[idx] = self.pscale[src], self.pdrift[src]
        self.px[idx], self.py[idx], self.pyaw[idx], self.plev[idx] = sx, sy, yaw, lv
        if k == n:
            self.w = np.full(n, 1.0 / n)
        else:
            keep = np.ones(n, dtype=bool)
            keep[idx] = False
            self.w[keep] *= (1.0 - weight) / max(self.w[keep].sum(), 1e-300)
            self.w[idx] = weight / k
        if not self.initialized:
            self.initialized = True
            self._odom_stamp = self._stamp
        if k == n:
            self.lost = False
            self._low_map_travel = 0.0
            self._last_fix = (float(x), float(y), float(sigma), self._fix_stamp, self._travel)
        self.stats["reseeds"] += 1
        level = logging.WARNING if k == n else logging.INFO
        log.log(level, "localizer: seeded %d hypotheses at (%.1f, %.1f), level %s: %s", k, x, y, self.levels[li], why)

    def _declare_lost(self, why: str) -> None:
        """Re-seed along the route (if set), else around the last fix (if recent), else widen the cloud.

        While lost, the next valid fix re-seeds the whole cloud around itself.
        """
        self.lost = True
        self.stats["widen"] += 1
        log.warning("localizer: lost (%s); widening", why)
        n = self.px.size
        mx, my = float(np.dot(self.w, self.px)), float(np.dot(self.w, self.py))
        since = self._travel - self._last_fix[4] if self._last_fix is not None else math.inf
        if self._route is not None:
            rx, ry, ryaw, rlev = recovery.sample_route(self._route, self.rng, mx, my, self.cfg.route_reseed_window_m, n)
            self.px, self.py, self.pyaw = rx, ry, ryaw
            self.plev = np.array([self.grid.level_index.get(float(v), 0) for v in rlev], dtype=np.int64)
            self.stats["reseeds"] += 1
        elif since <= self.cfg.route_reseed_window_m:  # around the last accepted fix, grown by the travel since
            fx, fy, fs = self._last_fix[:3]
            li = self._mode_level()
            self.px, self.py = recovery.sample_walkable(self.grid, self.rng, li, fx, fy, math.hypot(fs, since), n)
            self.plev = np.full(n, li, dtype=np.int64)
            self.pyaw = recovery.corridor_yaw(self.grid, self.rng, self.plev, self.px, self.py, 0.2)
            self.stats["reseeds"] += 1
        else:
            self.px = self.px + self.rng.normal(0.0, self.cfg.widen_sigma_m, n)
            self.py = self.py + self.rng.normal(0.0, self.cfg.widen_sigma_m, n)
            self.pyaw = wrap(self.pyaw + self.rng.normal(0.0, 0.5, n))
        self.w = np.full(n, 1.0 / n)
        self._low_map_travel = 0.0

    # ------------------------------------------------------------ levels
    def begin_level_change(self, target_level: float) -> None:
        """The robot starts riding an elevator / climbing stairs to `target_level`."""
        to = self.level_index(target_level)
        self._transition = (self._mode_level(), to)
        self._cache = None
        log.info("localizer: level change to %s begins", target_level)

    def end_level_change(self, level: float | None = None) -> None:
        """The ride / climb is over: every hypothesis moves to `level` (default: the begun target)."""
        if level is None:
            if self._transition is None:
                raise LocalizationError("end_level_change() without a level needs a begin_level_change() first")
            li = self._transition[1]
        else:
            li = self.level_index(level)
        self.plev[:] = li
        self._transition = None
        self._cache = None
        log.info("localizer: now on level %s", self.levels[li])

    # ----------------------------------------------------------- output
    def _mode_level(self) -> int:
        return int(np.argmax(np.bincount(self.plev, weights=self.w, minlength=len(self.levels))))

    def estimate(self) -> PoseEstimate:
        """The current PoseEstimate: moments of the main cluster of particles on the most likely level.

        lost is set while the filter re-seeds, when the main cluster holds less than half
        of the weight (competing hypotheses) or spreads wider than `lost_spread_m`.
        """
        if self._cache is not None:
            return self._cache
        if not self.initialized:
            raise LocalizationError("no estimate before reset(), reset_global() or a first fix")
        s = summarize(self.px, self.py, self.pyaw, self.plev, self.w, self._mode_level(), self.cfg.cluster_radius_m)
        ids = self.grid.edge_ids(np.full(int(s.sel.sum()), s.level_idx), self.px[s.sel], self.py[s.sel])
        edge, along = None, 0.0
        valid = ids >= 0
        if valid.any():
            votes = np.bincount(ids[valid], weights=self.w[s.sel][valid], minlength=len(self.grid.edges))
            e = self.grid.edges[int(np.argmax(votes))]
            edge, along = e.key, e.project(s.x, s.y)[0]
        sigma_xy = math.sqrt(max(float(np.linalg.eigvalsh(s.cov[:2, :2]).max()), 0.0))
        lost = self.lost or s.p_mode < 0.5 or sigma_xy > self.cfg.lost_spread_m
        conf = s.p_mode * math.exp(-sigma_xy / self.cfg.confidence_scale_m) * min(1.0, self._consistency / 0.5)
        if lost:
            conf *= 0.25
        self._cache = PoseEstimate(
            s.x,
            s.y,
            s.yaw,
            self.levels[s.level_idx],
            s.cov,
            edge,
            float(along),
            float(min(max(conf, 0.0), 1.0)),
            bool(lost),
            float(self._stamp),
        )
        return self._cache

    @property
    def particles(self) -> dict[str, np.ndarray]:
        """Copies of the particle arrays: x, y, yaw, level (values of `levels`), w, scale, drift (each (N,))."""
        lv = np.asarray(self.levels)[self.plev]
        return {
            "x": self.px.copy(),
            "y": self.py.copy(),
            "yaw": self.pyaw.copy(),
            "level": lv,
            "w": self.w.copy(),
            "scale": self.pscale.copy(),
            "drift": self.pdrift.copy(),
        }
