//! `--record DIR`: a sink writing the run as a dataset (kinesight-dataset's format), with the
//! true `camera_from_target` and the joints of every frame.

use std::path::PathBuf;

use kinesight_dataset::{DatasetWriter, FrameRecord, WriterOptions};

use crate::run::{FrameLog, RunInfo, Sink, SinkError, Summary};

/// Records every frame of a run into a dataset folder.
#[derive(Debug)]
pub struct RecordSink {
    dir: PathBuf,
    writer: Option<DatasetWriter>,
}

impl RecordSink {
    /// A recorder into `dir` (created when the run starts; it must not hold a dataset yet).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), writer: None }
    }
}

impl Sink for RecordSink {
    fn start(&mut self, info: &RunInfo) -> Result<(), SinkError> {
        let options = WriterOptions { joints: info.model.dof(), ..WriterOptions::default() };
        self.writer = Some(DatasetWriter::create(&self.dir, &info.camera, options)?);
        Ok(())
    }

    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        let writer = self.writer.as_mut().ok_or("the recorder was not started")?;
        let q: Vec<f64> = log.arm.q.iter().copied().collect();
        let record = FrameRecord::at(log.arm.time)
            .with_pose(&log.frame.truth.targets[0].camera_from_target)
            .with_joints(&q);
        writer.write_frame(&log.frame.image, &record)?;
        Ok(())
    }

    fn finish(&mut self, _summary: Option<&Summary>) -> Result<(), SinkError> {
        if let Some(writer) = self.writer.take() {
            writer.finish()?;
        }
        Ok(())
    }
}
