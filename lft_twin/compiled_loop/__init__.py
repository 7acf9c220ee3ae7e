"""The compiled loop: Main.vi, the plant components, the logging and the physics in one numba call.

The readable co-simulation loop (:meth:`lft_twin.sim.Simulation.run`) steps the rig's controller and
every plant component from Python at their rates. Whenever nothing can happen that needs Python -
the test sequence is waiting (for a move, a timer, the load to enter or leave its band), no button is
touched, the sample is not on the scale - the loop hands a *segment* of ticks to
:func:`lft_twin.compiled_loop.segment.run_segment`, which runs the same loop in numba and returns
at the first tick where the sequence, the scale, a fast-forward decision, the progress report or
the end of the series needs Python again.

- :mod:`~lft_twin.compiled_loop.mirrors`: compiled mirrors of the LabVIEW PID, the pneumatic chain,
  the load cells and DAQ converters and the thermal step, line for line the readable code's
  arithmetic (``tests/test_compiled_loop.py`` holds each to its reference, bit for bit);
- :mod:`~lft_twin.compiled_loop.segment`: the segment itself;
- :mod:`~lft_twin.compiled_loop.bridge`: when a segment may run, and the copy of the Python
  objects' state into the segment's arrays and back.

A run with the compiled loop gives the same numbers as the readable loop, bit for bit (the test
runs the quickstart both ways).
"""
