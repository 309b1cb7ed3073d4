from sim.app.entry import main

raise SystemExit(main())
