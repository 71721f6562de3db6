"""Time-loop kernels: each runs a whole loading or relaxation phase inside numba.

Every kernel takes the kernel state ``ks`` (``kernel_state.KernelState``) and the scalar
parameters ``prm`` (``scalars.DemScalars``), mutates the state in place and returns
``(status, steps)`` plus what it measured in output arrays. Phases:
``shake`` (fixed cell, until every grain has travelled a distance), ``compress`` (isotropic
strain rate until a mean pressure), ``relax`` (servo on chosen components or a fixed cell, until
an equilibrium level), ``apply_h`` (a displacement-gradient increment at a constant rate, cell
ending exactly at (I + h) @ hc_start; ``strain_through`` the same without a first rebuild,
returning the stress), and ``biaxial`` (axial strain rate, lateral servo or
constant area, sampled every increment of axial strain). The kernels release the GIL, so a
thread pool runs them in parallel.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from femdem_cli.dem.contact import cell_rate_dashpot_sum, contact_loop
from femdem_cli.dem.engine import (ENERGY_GROWTH, KINETIC_BLOWUP, OK, force_rebuild, step,
                                   stress_of)
from femdem_cli.dem.equilibrium import (C_KINETIC_ALL, C_MECHANICAL, N_CRIT, criteria,
                                        level_met)
from femdem_cli.dem.integrators import GEAR3
from femdem_cli.dem.kernel_state import ST_CONTACTS
from femdem_cli.dem.servo import N_STATE, contact_onsets, predictive_rate, servo_rates
from femdem_cli.dem.cell import area


@njit(cache=True, nogil=True)
def shake(ks, prm, target, travelled, max_steps):
    """Fixed cell; run until travelled[i] >= target[i] for every grain (or max_steps)."""
    status = force_rebuild(ks, prm)
    if status != OK:
        return status, 0
    v = ks.v
    dt = prm.dt
    L = np.zeros((2, 2))
    n = v.shape[0]
    for k in range(max_steps):
        status = step(ks, prm, L, False, False, False)
        if status != OK:
            return status, k + 1
        done = True
        for i in range(n):
            travelled[i] += dt * np.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2)
            if travelled[i] < target[i]:
                done = False
        if done:
            return OK, k + 1
    return OK, max_steps


@njit(cache=True, nogil=True)
def compress(ks, prm, rate, p_target, max_steps):
    """Isotropic strain rate -rate on xx and yy (no shear) until mean pressure >= p_target.

    Returns (status, steps, reached).
    """
    status = force_rebuild(ks, prm)
    if status != OK:
        return status, 0, False
    L = np.zeros((2, 2))
    L[0, 0] = -rate
    L[1, 1] = -rate
    sig = np.zeros((2, 2))
    for k in range(max_steps):
        status = step(ks, prm, L, False, False, True)
        if status != OK:
            return status, k + 1, False
        stress_of(ks, sig)
        if -0.5 * (sig[0, 0] + sig[1, 1]) >= p_target:
            return OK, k + 1, True
    return OK, max_steps, False


# what ``relax`` is asked: the servo (mask (4,) int64 of the controlled components xx, yy, xy,
# yx, their target stress (2, 2), proportional and integral gains per step, the rate cap), the
# equilibrium level and its checks (after min_steps, every check_every, at most max_steps), and
# the stress tolerance of the controlled components, in units of P
Hold = namedtuple("Hold", ("mask", "target", "gain", "ki", "max_rate", "level", "min_steps",
                           "max_steps", "check_every", "stress_tol"))
NO_SERVO = np.zeros(4, np.int64)
BOTH_AXES = np.array([1, 1, 0, 0], np.int64)  # sigma_xx and sigma_yy servoed, no shear
AXES_AND_SHEAR = np.array([1, 1, 1, 0], np.int64)  # and sigma_xy through L_xy (the cell shears)


def make_hold(*, mask, target, gain, ki, max_rate, level, min_steps, max_steps, check_every,
         stress_tol) -> Hold:
    """A :data:`Hold` of one numba type whatever the caller's number types (an int where a
    float is meant would compile ``relax`` a second time)."""
    return Hold(np.ascontiguousarray(mask, np.int64), np.ascontiguousarray(target, np.float64),
                float(gain), float(ki), float(max_rate), int(level), int(min_steps),
                int(max_steps), int(check_every), float(stress_tol))


@njit(cache=True, nogil=True)
def relax(ks, prm, hold, crit, sig):
    """Relax to an equilibrium level; servo the masked components to their target meanwhile.

    ``hold`` (:data:`Hold`): criteria are checked every ``check_every`` steps once
    ``min_steps`` have run; the phase ends when the level is met and every controlled
    component is within ``stress_tol * P``. Fills crit (N_CRIT,) and sig (2, 2) from the last
    check. Returns (status, steps, reached).
    """
    mask, target, gain, ki, max_rate = (hold.mask, hold.target, hold.gain, hold.ki,
                                        hold.max_rate)
    level, min_steps, max_steps = hold.level, hold.min_steps, hold.max_steps
    check_every, stress_tol = hold.check_every, hold.stress_tol
    status = force_rebuild(ks, prm)
    if status != OK:
        return status, 0, False
    L = np.zeros((2, 2))
    integ = np.zeros(4)
    dt = prm.dt
    P = prm.pressure
    servo = mask.sum() > 0
    hc = ks.hc
    stiff = ks.stiff
    energy = -1.0
    for k in range(max_steps):
        check = (k + 1) >= min_steps and ((k + 1 - min_steps) % check_every == 0)
        if servo and k > 0:  # the first step has no force evaluation to servo on yet
            stress_of(ks, sig)
            servo_rates(sig, stiff, area(hc), mask, target, gain, ki, max_rate, dt, integ, L)
        if check:
            # criteria and stress are judged with the cell held fixed: no dashpot answer
            # to the servo's own rate in the stress that is compared with the target
            L[:, :] = 0.0
        status = step(ks, prm, L, check, servo, servo)
        if status != OK:
            return status, k + 1, False
        if check:
            criteria(ks, prm, crit)
            if crit[C_KINETIC_ALL] > prm.estar_max:
                return KINETIC_BLOWUP, k + 1, False
            # in a fixed cell no work enters: dissipation only lowers the energy, and the
            # leapfrog's energy error is far below 1% (0.07% at f_dt 0.1 without damping)
            if not servo and energy > 0.0 and crit[C_MECHANICAL] > 1.01 * energy:
                return ENERGY_GROWTH, k + 1, False
            energy = crit[C_MECHANICAL]
            stress_of(ks, sig)
            ok = level_met(crit, level)
            if ok and servo:
                comps = ((0, 0), (1, 1), (0, 1), (1, 0))
                for c in range(4):
                    if mask[c] != 0:
                        a, b = comps[c]
                        if abs(sig[a, b] - target[a, b]) > stress_tol * P:
                            ok = False
            if ok:
                return OK, k + 1, True
    return OK, max_steps, False


@njit(cache=True, nogil=True)
def apply_h(ks, prm, h, n_steps):
    """Apply the displacement-gradient increment h (2, 2) over n_steps at a constant rate.

    The cell follows hc_k = hc_0 + (k/n) h hc_0 and ends exactly at (I + h) hc_0.
    Returns (status, steps).
    """
    sig = np.zeros((2, 2))
    status, k, _, _ = strain_through(ks, prm, h, n_steps, True, False, 1, False, sig)
    return status, k


@njit(cache=True, nogil=True)
def strain_through(ks, prm, h, n_steps, rebuild, measure, mean_steps, rate_free, sig):
    """Strain one REV by h (2, 2) over n_steps at a constant rate, in place.

    The cell follows hc_k = hc_0 + (k/n) h hc_0 and ends exactly at (I + h) hc_0 (``apply_h``
    is this with a rebuild first; the explicit scheme's resident REVs call it without, see
    ``resident.py``). sig (2, 2) gets the stress of the last step's force evaluation, or with
    mean_steps m > 1 the mean of the stresses of the last min(m, n_steps) force evaluations;
    with ``rate_free`` each without the dashpot forces the cell's imposed strain rate drives
    (``contact.cell_rate_dashpot_sum``). Returns (status, steps, contacts,
    grains_in_contact); the last two only with ``measure``.
    """
    if rebuild:
        status = force_rebuild(ks, prm)
        if status != OK:
            return status, 0, 0.0, 0.0
    hc = ks.hc
    dt = prm.dt
    hc0 = hc.copy()
    dH = np.zeros((2, 2))
    for a in range(2):
        for b in range(2):
            dH[a, b] = h[a, 0] * hc0[0, b] + h[a, 1] * hc0[1, b]
    L = np.zeros((2, 2))
    averaged = mean_steps > 1
    first = n_steps - min(mean_steps, n_steps)   # the first step whose stress is averaged
    one = np.zeros((2, 2))
    total = np.zeros((2, 2))
    rated = np.zeros((2, 2))     # the imposed rate's dashpot share of the sampled step's sum
    for k in range(n_steps):
        det = hc[0, 0] * hc[1, 1] - hc[0, 1] * hc[1, 0]
        c = 1.0 / (n_steps * dt * det)
        for a in range(2):
            L[a, 0] = c * (dH[a, 0] * hc[1, 1] - dH[a, 1] * hc[1, 0])
            L[a, 1] = c * (dH[a, 1] * hc[0, 0] - dH[a, 0] * hc[0, 1])
        last = k == n_steps - 1
        sampled = last or (averaged and k >= first)
        if rate_free and sampled:
            cell_rate_dashpot_sum(ks, L, prm.kn, rated)
        status = step(ks, prm, L, last and measure, False, sampled)
        if status != OK:
            return status, k + 1, 0.0, 0.0
        if rate_free and sampled:
            ks.fl[:, :] -= rated
        f = (k + 1.0) / n_steps
        for a in range(2):
            for b in range(2):
                hc[a, b] = hc0[a, b] + f * dH[a, b]
        if averaged and k >= first and not last:
            stress_of(ks, one)
            total += one
    for a in range(2):
        for b in range(2):
            hc[a, b] = hc0[a, b] + dH[a, b]
    stress_of(ks, sig)
    if averaged:
        total += sig
        for a in range(2):
            for b in range(2):
                sig[a, b] = total[a, b] / (n_steps - first)
    contacts = 0.0
    grains = 0.0
    if measure:
        contacts = ks.stats[ST_CONTACTS]
        for i in range(ks.ncont.shape[0]):
            if ks.ncont[i] > 0:
                grains += 1.0
    return OK, n_steps, contacts, grains


@njit(cache=True, nogil=True)
def biaxial(ks, prm, rate, constant_volume, free_shear, sigma_lat, gain, max_rate, max_strain,
            sample_every, samples, servo_err):
    """Biaxial compression: L_yy = -rate, L_yx = 0, lateral servo or constant area, and either
    L_xy = 0 (``free_shear`` False: the cell keeps its shear, the REV may carry a shear stress)
    or L_xy servoed to sigma_xy = 0 (the cell shears freely, as a homogeneous FE specimen
    between smooth platens lets its Gauss points do).

    The servos are ``servo.predictive_rate`` (gain: the fraction of the predicted error
    removed per step; max_rate: cap on |L_xx| and |L_xy|), told of the contacts about to close
    by ``servo.contact_onsets`` (leapfrog only: the Gear predictor moves the grains inside the
    step, after the servo has run).

    Samples every ``sample_every`` of axial strain eps_a = 1 - hc_yy / hc_yy(0) into
    samples (k, 6+N_CRIT): [eps_a, sxx, sxy, syx, syy, area, *criteria]; sample 0 is the REV at
    rest before loading, the others are taken under load (dashpot stresses included). servo_err (6,) gets
    the max and mean of |sxx - sigma_lat| / |sigma_lat| over all steps, the step count, the
    axial strain of the max, and the max and mean of |sxy| / |sigma_lat| (with ``free_shear``).
    Returns (status, steps, n_samples).
    """
    status = force_rebuild(ks, prm)
    if status != OK:
        return status, 0, 0
    hc = ks.hc
    stiff = ks.stiff
    dt = prm.dt
    H0 = hc[1, 1]
    L = np.zeros((2, 2))
    L[1, 1] = -rate
    if constant_volume:
        L[0, 0] = (1.0 / (1.0 - dt * rate) - 1.0) / dt
    target = np.zeros((2, 2))
    target[0, 0] = sigma_lat
    state = np.zeros(N_STATE)
    onset = np.zeros(2)
    shear_state = np.zeros(N_STATE)
    shear_onset = np.zeros(2)
    lateral_servo = not constant_volume
    predict_onsets = prm.integrator != GEAR3
    hc_last = hc.copy()  # the cell of the last force evaluation
    hc_ref = ks.hc_ref.copy()  # a change means the pair list was rebuilt since
    sig = np.zeros((2, 2))
    crit = np.zeros(N_CRIT)
    cap = samples.shape[0]
    # sample 0 is the REV at rest (eps_a = 0, sigma = -sigma0 I), before any rate is imposed
    status = measure(ks, prm, crit, sig)
    if status != OK:
        return status, 0, 0
    samples[0, 0] = 0.0
    samples[0, 1] = sig[0, 0]
    samples[0, 2] = sig[0, 1]
    samples[0, 3] = sig[1, 0]
    samples[0, 4] = sig[1, 1]
    samples[0, 5] = area(hc)
    for c in range(N_CRIT):
        samples[0, 6 + c] = crit[c]
    ns = 1
    next_sample = sample_every
    err_max = 0.0
    err_at = 0.0
    err_sum = 0.0
    shear_max = 0.0
    shear_sum = 0.0
    k = 0
    while True:
        eps = 1.0 - hc[1, 1] / H0
        if eps > max_strain + 0.5 * rate * dt or ns >= cap and eps >= next_sample:
            break
        take = eps >= next_sample - 1e-12 and ns < cap
        stress_of(ks, sig)
        if (lateral_servo or free_shear) and k > 0:
            relisted = False
            if predict_onsets:
                for a in range(2):
                    for b in range(2):
                        relisted = relisted or ks.hc_ref[a, b] != hc_ref[a, b]
                        hc_ref[a, b] = ks.hc_ref[a, b]
            if lateral_servo:
                if predict_onsets:
                    contact_onsets(ks, L, 0, 0, hc_last, dt, relisted, prm.kn, onset)
                predictive_rate(sig, stiff, area(hc), 0, target, gain, max_rate, dt, onset,
                                state, L)
            if free_shear:
                if predict_onsets:
                    contact_onsets(ks, L, 0, 1, hc_last, dt, relisted, prm.kn, shear_onset)
                predictive_rate(sig, stiff, area(hc), 2, target, gain, max_rate, dt,
                                shear_onset, shear_state, L)
        a_start = area(hc)
        hc_last[:, :] = hc
        status = step(ks, prm, L, take, lateral_servo or free_shear, True)
        if status != OK:
            return status, k + 1, ns
        k += 1
        stress_of(ks, sig)
        if k > 1:
            e = abs(sig[0, 0] - sigma_lat) / abs(sigma_lat)
            if e > err_max:
                err_max = e
                err_at = eps
            err_sum += e
            es = abs(sig[0, 1]) / abs(sigma_lat)
            if es > shear_max:
                shear_max = es
            shear_sum += es
        if take:
            criteria(ks, prm, crit)
            if crit[C_KINETIC_ALL] > prm.estar_max:
                return KINETIC_BLOWUP, k, ns
            samples[ns, 0] = eps
            samples[ns, 1] = sig[0, 0]
            samples[ns, 2] = sig[0, 1]
            samples[ns, 3] = sig[1, 0]
            samples[ns, 4] = sig[1, 1]
            samples[ns, 5] = a_start
            for c in range(N_CRIT):
                samples[ns, 6 + c] = crit[c]
            ns += 1
            next_sample = ns * sample_every
    servo_err[0] = err_max
    servo_err[1] = err_sum / max(k - 1, 1)
    servo_err[2] = k
    servo_err[3] = err_at
    servo_err[4] = shear_max
    servo_err[5] = shear_sum / max(k - 1, 1)
    return OK, k, ns


@njit(cache=True, nogil=True)
def measure(ks, prm, crit, sig):
    """Evaluate forces, stress and criteria of the current state without moving it.

    The tangential history is restored, so measuring twice gives the same answer.
    """
    status = force_rebuild(ks, prm)
    if status != OK:
        return status
    keep = ks.ft.copy()
    L = np.zeros((2, 2))
    contact_loop(ks, L, prm.kn, prm.kt, prm.mu, prm.dt, prm.overlap_max, True, True)
    ks.ft[:] = keep
    criteria(ks, prm, crit)
    stress_of(ks, sig)
    return OK
