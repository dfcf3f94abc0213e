"""The synthetic thermal world: scenes, camera paths and a ray caster, in ``tidy`` because training
renders clean frames from it (``tidy.data``); ``harness.datasets.synthetic`` is a reader over it
that adds the simulated camera noise's time stream, the IMU and the ground truth as frames.

* :mod:`tidy.sim.scene` - box scenes with painted temperature textures.
* :mod:`tidy.sim.render` - the ray caster, :class:`~tidy.sim.render.Renderer`.
* :mod:`tidy.sim.trajectories` - smooth, closed-form camera paths through a scene.
* :mod:`tidy.sim.world` - one scene + one path + one camera: clean raw frames at path times.
"""
