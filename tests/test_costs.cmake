# The expected cost of the long tests (seconds on an idle 2-core machine), read by ctest after
# the tests are discovered (tests/CMakeLists.txt). `ctest -j` starts the costliest first, so on
# a clean clone, which has no Testing/Temporary/CTestCostData.txt yet, a 47 s test does not start
# last and run alone on one core. Once ctest has timed a test, its measured time takes over.
# A name that no longer exists is ignored; tests that take a second or two need no entry, nor
# the Slurm test (RUN_SERIAL: it runs alone wherever it is placed; added after this file is read).
foreach(entry
    "Table1Slow.CounterMagnetRaisesCarriersInTheNipAndShearPerContact=47"
    "ServeProcess.WorkerKilledMidJobResumesFromItsCheckpointToTheSameResult=23"
    "ServeProcess.ServerKilledMidSweepWithRealWorkersFinishesEveryJobOnce=18"
    "ServeProcess.WorkerKilledMidJobIsRequeuedAndCompletesWithTheSameResult=17"
    "ServeProcess.SweepEndToEndWithRealWorkersGivesASummaryTable=15"
    "WorkerSignal.SigtermRunsOnToTheNextCheckpointReleasesAndTheJobResumesElsewhere=14"
    "WorkerSignal.SigtermWithNoGraceStopsAtOnceFromTheLastCheckpoint=13"
    "StudyService.TinyStudyViaTheServiceGivesTheLocalStudysNumbers=7"
    "StudyCommand.TinyStudyWritesCsvChartReportWithOneEntryPerVariant=7"
    "ResumeSlow.KilledTwoThreadRunResumesToTheSameResult=5"
    "DiskFullCli.WorkerRecordsTheJobFailedWithNoSpaceAndRunsTheNextOneOnceSpaceIsBack=5"
    "RunShutdown.WithGraceRunsOnToTheNextCheckpointAndResumesFromIt=4"
    "RunShutdown.StopsAtOnceWithoutGraceAndResumesToTheUndisturbedResult=4"
    "ServerKill.KilledUnderSubmissionAndHeartbeatTrafficLosesNothingAndRunsNothingTwice=3"
    "ServeProcess.LeaseOfASilentWorkerExpiresAndTheJobIsRequeued=3"
    "ResumeSlow.KilledRunResumesFromItsCheckpointToTheSameResult=3")
  string(REPLACE "=" ";" pair "${entry}")
  list(GET pair 0 test_name)
  list(GET pair 1 cost_s)
  set_tests_properties("${test_name}" PROPERTIES COST "${cost_s}")
endforeach()
