"""The armsim application on top of the run's core (:mod:`sim`): the command line
(:mod:`sim.app.cli`), ``armsim run`` (:mod:`sim.app.run`: scenarios in worker processes,
:mod:`sim.app.pool`), one scenario's job (:mod:`sim.app.job`: plan, simulate, measure, plot,
render) written into its output folder (:mod:`sim.app.output`), figures (:mod:`sim.app.plots`),
videos (:mod:`sim.app.render`), sweeps (:mod:`sim.app.sweep`) and their report
(:mod:`sim.app.report`). The core never imports the application."""
