"""Whether MuJoCo can render off-screen here (an OpenGL context through EGL)."""

from functools import lru_cache


@lru_cache(maxsize=1)
def gl_available() -> bool:
    from spacerl.envs.circle import PointCircleEnv

    env = PointCircleEnv(render_mode="rgb_array", width=8, height=8)
    env.reset(seed=0)
    try:
        env.render()
    except Exception:  # any failure to get a GL context means: skip the rendering tests
        return False
    finally:
        env.close()
    return True
