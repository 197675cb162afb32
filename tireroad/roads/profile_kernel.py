"""Placeholder: the compiled 2D profiles (FLAT only, kind 0) until the full set lands."""

from tireroad import jit


@jit.kernel
def profile_values_kernel(kind, params, xr, yr, z, dz_dxr, dz_dyr, mu_factor):
    """z, dz/dxr, dz/dyr and the friction factor of profile ``kind`` into the output arrays."""
    for i in range(xr.shape[0]):
        z[i], dz_dxr[i], dz_dyr[i], mu_factor[i] = 0.0, 0.0, 0.0, 1.0
