"""RGB-D camera: ray casting a heightfield into a colour image, a depth image and a point cloud.

The TRAL robot carries a structured-light RGB-D camera at 30 Hz looking at the terrain in
front of it (Sec. V-A). Here it is a pinhole camera mounted ``MOUNT_HEIGHT`` above the
ground and pitched down by ``MOUNT_PITCH_DEG``. Each pixel ray is intersected with the
heightfield in a vectorised way, every step one ``cv2.remap`` over the whole image:

1. a plane is fitted to the ground in view and the residual heights bound the surface
   between two parallel planes, which brackets every ray's hit;
2. the bracket is sampled at ``K`` depths (``K`` grows with the relief), the first sample
   below the surface is the first-hit bracket (coarse occlusion);
3. a few regula-falsi steps refine the hit inside that bracket.

On relief that needs more than two search steps, steps 2–3 run on every other pixel and
row; the depth is upsampled and every full-resolution pixel takes a chord step (slope of
the fitted plane) and a secant step towards its own hit. Occlusion edges are then placed to within a
pixel or two.

Colour is the Lambertian radiance map of the run (albedo, sun / ceiling light, normals of
the heightfield; no cast shadows, no specular highlights) at the hit point, gamma-encoded
with photon and read noise. Depth is the z-depth with the structured-light axial noise
model ``σ(z) = 1.2 mm + 1.9 mm · (z − 0.4 m)²`` (the quadratic growth of triangulation
error with range) and no return beyond ``DEPTH_RANGE``; invalid pixels are 0. The point
cloud back-projects the noisy depth into the robot frame (x forward, y left, z up, origin
on the ground under the robot centre).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .heightfield import Heightfield

MOUNT_X = 0.20  # m ahead of the robot centre
MOUNT_HEIGHT = 0.40  # m above the ground
MOUNT_PITCH_DEG = 30.0  # downwards
HFOV_DEG = 60.0
DEPTH_RANGE = (0.3, 4.5)  # m, structured-light working range
FAR = 12.0  # m; rays that have not hit the ground by then see the horizon
# Ground region whose relief bounds the ray search: the camera's footprint (level ground:
# 0.3 m to 3.5 m ahead, +-2 m wide) with a margin for the robot's pitch and roll.
VIEW_AHEAD, VIEW_HALF_WIDTH = 6.0, 2.6
COARSE_MIN_SIDE = 128  # pixels; smaller images are searched at full resolution


def rotation_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body-to-world rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (ROS convention: pitch > 0 is nose down)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def camera_to_body() -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation taking camera coordinates (x right, y down, z forward) to the robot frame."""
    a = np.radians(MOUNT_PITCH_DEG)
    right, down, fwd = np.array([0.0, -1.0, 0.0]), np.array([-np.sin(a), 0.0, -np.cos(a)]), np.array(
        [np.cos(a), 0.0, -np.sin(a)])
    return np.stack([right, down, fwd], axis=1), np.array([MOUNT_X, 0.0, MOUNT_HEIGHT])


@dataclass(frozen=True)
class Frame:
    """One camera frame.

    Attributes
    ----------
    index : int
        Frame number in the run (30 Hz).
    t : float
        Timestamp (s).
    rgb : uint8 (H, W, 3)
        Colour image.
    depth : float32 (H, W)
        Z-depth in metres, 0 where the sensor returned nothing.
    points : float32 (N, 3)
        Point cloud of the valid depth pixels in the robot frame (x forward, y left, z up).
    """

    index: int
    t: float
    rgb: np.ndarray
    depth: np.ndarray
    points: np.ndarray


def _first_hit(height, ox, oy, gdx, gdy, dz, cz, s_lo, s_hi, k):
    """March ``k`` depths from ``s_lo`` to ``s_hi``; return the first bracket ``sa, fa, sb, fb`` and ``found``.

    ``f(s)`` is the ray's height above the ground at depth ``s``; a bracket has ``fa > 0 >= fb``.
    """

    def f_at(s):
        g = cv2.remap(height, ox + s * gdx, oy + s * gdy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return cz + s * dz - g

    span = (s_hi - s_lo) / np.float32(k - 1)
    sa = s_lo.copy()
    fa = f_at(sa)
    found = fa <= 0  # below the surface at the near end already (steep relief close by): keep it
    sb, fb = sa.copy(), fa.copy()
    s_prev, f_prev = sa.copy(), fa.copy()
    for i in range(1, k):
        s = s_lo + np.float32(i) * span
        f = f_at(s)
        new = f <= 0
        new &= ~found
        np.copyto(sa, s_prev, where=new)
        np.copyto(fa, f_prev, where=new)
        np.copyto(sb, s, where=new)
        np.copyto(fb, f, where=new)
        found |= new
        s_prev, f_prev = s, f
    return sa, fa, sb, fb, found


def _regula_falsi(f_at, sa, fa, sb, fb, n: int) -> np.ndarray:
    """``n`` regula-falsi steps inside the brackets ``[sa, sb]`` (``fa > 0 >= fb``); returns the last estimate."""
    s_new = sb
    for _ in range(n):
        s_new = sa + (sb - sa) * (fa / np.maximum(fa - fb, np.float32(1e-9)))
        f_new = f_at(s_new)
        above = f_new > 0
        np.copyto(sa, s_new, where=above)
        np.copyto(fa, f_new, where=above)
        below = ~above
        np.copyto(sb, s_new, where=below)
        np.copyto(fb, f_new, where=below)
    return s_new


class Camera:
    """Pinhole RGB-D camera of ``width × height`` pixels (horizontal field of view ``HFOV_DEG``)."""

    def __init__(self, width: int, height: int, noise_scale: float = 1.0):
        self.width, self.height = int(width), int(height)
        # Multiplier of both noise standard deviations (SensingConditions.camera_noise).
        self.noise_scale = float(noise_scale)
        self.f = 0.5 * self.width / np.tan(np.radians(HFOV_DEG) / 2)
        self.cx, self.cy = (self.width - 1) / 2, (self.height - 1) / 2
        u = (np.arange(self.width, dtype=np.float32) - self.cx) / self.f
        v = (np.arange(self.height, dtype=np.float32) - self.cy) / self.f
        self.u, self.v = np.meshgrid(u, v)  # normalised image coordinates, ray (u, v, 1) in camera frame
        # Pixel rays in the robot frame, scaled so that a z-depth of 1 m gives the point.
        self.R_bc, self.t_bc = camera_to_body()
        R = self.R_bc
        self.ray_b = [(R[i, 0] * self.u + R[i, 1] * self.v + np.float32(R[i, 2])).astype(np.float32) for i in range(3)]

    def _rays(self, R_wc: np.ndarray):
        u, v = self.u, self.v
        return [(R_wc[i, 0] * u + R_wc[i, 1] * v + np.float32(R_wc[i, 2])).astype(np.float32) for i in range(3)]

    def render(self, hf: Heightfield, radiance: np.ndarray, pose: tuple[float, ...], rng: np.random.Generator,
               sky: tuple[float, float, float], t: float = 0.0, index: int = 0) -> Frame:
        """Render the frame seen from body pose ``(x, y, z, roll, pitch, yaw)`` (world frame).

        Parameters
        ----------
        hf : Heightfield
            The ground.
        radiance : float32 (ny, nx, 3)
            Shaded radiance map of the run (:meth:`Heightfield.radiance`).
        pose : tuple of 6 floats
            Position of the ground point under the robot centre and body attitude.
        rng : numpy.random.Generator
            Sensor noise.
        sky : (float, float, float)
            Linear RGB radiance of rays that miss the ground (sky, corridor walls).
        """
        x, y, z, roll, pitch, yaw = pose
        R_wb = rotation_zyx(roll, pitch, yaw)
        R_wc = R_wb @ self.R_bc
        c = np.array([x, y, z]) + R_wb @ self.t_bc
        dx, dy, dz = self._rays(R_wc)
        inv = np.float32(1.0 / hf.cell)
        ox, oy = np.float32((c[0] - hf.x0) / hf.cell), np.float32((c[1] - hf.y0) / hf.cell)
        gdx, gdy = dx * inv, dy * inv  # grid cells per metre of depth
        height = hf.height

        def h_at(s):
            return cv2.remap(height, ox + s * gdx, oy + s * gdy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

        # Ground plane in view and the residual band around it (brackets every hit).
        j0 = max(0, int((x - 0.5 - hf.x0) / hf.cell))
        j1 = min(hf.shape[1], int((x + VIEW_AHEAD - hf.x0) / hf.cell))
        i0 = max(0, int((y - VIEW_HALF_WIDTH - hf.y0) / hf.cell))
        i1 = min(hf.shape[0], int((y + VIEW_HALF_WIDTH - hf.y0) / hf.cell))
        patch = height[i0:i1:4, j0:j1:4].astype(np.float64)
        gy, gx = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
        A = np.column_stack([np.ones(patch.size), gx.ravel(), gy.ravel()])
        coef, *_ = np.linalg.lstsq(A, patch.ravel(), rcond=None)
        resid = patch.ravel() - A @ coef
        rmin, rmax = float(resid.min()) - 0.005, float(resid.max()) + 0.005
        bx, by = coef[1] / (4 * hf.cell), coef[2] / (4 * hf.cell)  # plane slopes per metre
        a0 = coef[0] - bx * (hf.x0 + j0 * hf.cell) - by * (hf.y0 + i0 * hf.cell)  # plane: z = a0 + bx X + by Y
        e0 = np.float32(c[2] - (a0 + bx * c[0] + by * c[1]))  # camera height above the plane
        e1 = dz - np.float32(bx) * dx - np.float32(by) * dy  # rate of change along the ray
        down = e1 < -1e-4
        with np.errstate(divide="ignore", invalid="ignore"):
            s_lo = np.where(down, (rmax - e0) / e1, DEPTH_RANGE[0] / 2)
            s_hi = np.where(down, (rmin - e0) / e1, FAR)
        s_lo = np.clip(s_lo, 0.05, FAR).astype(np.float32)
        s_hi = np.clip(s_hi, 0.05, FAR).astype(np.float32)
        # Coarse first-hit search: f(s) = ray height - ground height, positive above the ground.
        k = int(np.clip(np.ceil((rmax - rmin) / 0.05), 1, 7)) + 1
        cz = np.float32(c[2])
        n_refine = 1 if rmax - rmin < 0.03 else (2 if rmax - rmin < 0.1 else 3)
        if k > 2 and min(self.width, self.height) >= COARSE_MIN_SIDE:
            # Rough relief: search and refine on every other pixel and row, upsample the depth,
            # then refine every full-resolution pixel on its own.
            sub = (slice(None, None, 2), slice(None, None, 2))
            gx_s, gy_s, dz_s = gdx[sub], gdy[sub], dz[sub]

            def f_sub(s):
                g = cv2.remap(height, ox + s * gx_s, oy + s * gy_s, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                return cz + s * dz_s - g

            sa, fa, sb, fb, found = _first_hit(height, ox, oy, gx_s, gy_s, dz_s, cz, s_lo[sub], s_hi[sub], k)
            s_c = _regula_falsi(f_sub, sa, fa, sb, fb, n_refine)
            size = (self.width, self.height)
            found = cv2.resize(found.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0
            s_hit = np.clip(cv2.resize(s_c, size, interpolation=cv2.INTER_LINEAR), s_lo, s_hi)
            # One chord step with the plane's slope (bounded: 2 % of the depth), then one secant
            # step through both points, which uses the pixel's own local slope (steep faces).
            s0 = s_hit
            f0 = cz + s0 * dz - h_at(s0)
            s1 = s0 - np.clip(f0 / np.minimum(e1, -1e-3), -0.02 * s0, 0.02 * s0)
            f1 = cz + s1 * dz - h_at(s1)
            df = f1 - f0
            ok = np.abs(df) > 1e-6
            s2 = s1 - f1 * (s1 - s0) / np.where(ok, df, 1.0)
            ok &= np.abs(s2 - s0) < 0.05 * s0
            s_hit = np.where(ok, s2, s1)
        else:
            sa, fa, sb, fb, found = _first_hit(height, ox, oy, gdx, gdy, dz, cz, s_lo, s_hi, k)

            def f_full(s):
                return cz + s * dz - h_at(s)

            s_hit = _regula_falsi(f_full, sa, fa, sb, fb, n_refine)
        hit = found & (s_hit > 0)
        mx, my = ox + s_hit * gdx, oy + s_hit * gdy
        col = cv2.remap(radiance, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if not hit.all():
            col[~hit] = np.asarray(sky, dtype=np.float32)
        # Sensor noise. OpenCV's generator (seeded from the run's generator, so still
        # deterministic) is several times faster than numpy's for a full frame.
        h, w = self.height, self.width
        noise = np.empty((h, 2 * w), dtype=np.float32)
        cv2.setRNGSeed(int(rng.integers(2**31 - 1)))
        cv2.randn(noise, 0.0, 1.0)
        noise = noise.reshape(h, w, 2)
        # Photon (signal-dependent) and read noise, gamma 2 encoding, 8 bits. The noise is drawn
        # once per pixel for the three channels (luminance noise; chroma noise is not modelled).
        lum = cv2.cvtColor(col, cv2.COLOR_RGB2GRAY)
        if self.noise_scale != 1:  # scaled only when asked, so the default frame is bit-identical
            noise *= np.float32(self.noise_scale)
        col += (noise[..., 0] * np.sqrt(0.0004 * lum + 0.00002))[..., None]
        np.maximum(col, 0.0, out=col)
        np.sqrt(col, out=col)
        rgb = cv2.convertScaleAbs(col, alpha=255.0)  # rounds and saturates to 0..255
        depth = s_hit
        depth += (0.0012 + 0.0019 * (depth - 0.4) ** 2) * noise[..., 1]
        valid = hit & (depth >= DEPTH_RANGE[0]) & (depth <= DEPTH_RANGE[1])
        depth[~valid] = 0.0
        # Back-projection: the body-frame ray of each pixel, scaled by its z-depth.
        pts = np.empty((h, w, 3), dtype=np.float32)
        for i in range(3):
            np.multiply(self.ray_b[i], depth, out=pts[..., i])
            pts[..., i] += np.float32(self.t_bc[i])
        points = pts.reshape(-1, 3) if valid.all() else pts[valid]
        return Frame(index=index, t=t, rgb=rgb, depth=depth, points=points)
