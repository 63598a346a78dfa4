//! `--record DIR`: a sink writing the run as a dataset (kinesight-dataset's format), with the
//! true `camera_from_target`, the joints and the commanded joint velocities of every frame.

use std::path::PathBuf;

use kinesight_dataset::{DatasetWriter, FrameRow, WriterOptions};

use crate::sink::{FrameLog, RunInfo, Sink, SinkError, Summary};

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
        let joints = info.model.as_ref().map_or(0, |m| m.dof());
        let options = WriterOptions { joints, commands: joints > 0, ..WriterOptions::default() };
        self.writer = Some(DatasetWriter::create(&self.dir, &info.camera, options)?);
        Ok(())
    }

    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        let writer = self.writer.as_mut().ok_or("the recorder was not started")?;
        let q: Vec<f64> = log.arm.q.iter().copied().collect();
        let mut record = FrameRow::at(log.arm.time).with_joints(&q);
        if q.len() == log.record.qd_command.len() && !q.is_empty() {
            record = record.with_command(&log.record.qd_command);
        }
        if let Some(truth) = &log.frame.truth {
            record = record.with_pose(&truth.camera_from_target);
        }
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
