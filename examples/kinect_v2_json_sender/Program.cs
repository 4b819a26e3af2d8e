// Copyright 2026 The finger_synth Authors
//
// Licensed under the Apache License, Version 2.0 (the "License");
// you may not use this file except in compliance with the License.
// You may obtain a copy of the License at
//
//     http://www.apache.org/licenses/LICENSE-2.0
//
// Unless required by applicable law or agreed to in writing, software
// distributed under the License is distributed on an "AS IS" BASIS,
// WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
// See the License for the specific language governing permissions and
// limitations under the License.

// UNTESTED EXAMPLE: written against the Kinect for Windows SDK 2.0 documentation, never built
// or run in this project (no Windows host here). It sends what the finger_synth kinect_bridge
// 'json_stream' source reads (format: finger_synth/sources/body_json.py): one JSON object per
// body frame, every tracked body with positions, orientations and tracking states.
//
// Usage: KinectJsonSender.exe <host> [port=9003] [udp|tcp]
// Build: csc /r:"%KINECTSDK20_DIR%Assemblies\Microsoft.Kinect.dll" Program.cs

using System;
using System.Globalization;
using System.Net.Sockets;
using System.Text;
using Microsoft.Kinect;

internal static class Program
{
    // The bridge refuses larger messages (the largest UDP payload over IPv4).
    private const int MaxMessageBytes = 65507;

    private static void Main(string[] args)
    {
        string host = args.Length > 0 ? args[0] : "127.0.0.1";
        int port = args.Length > 1 ? int.Parse(args[1], CultureInfo.InvariantCulture) : 9003;
        bool tcp = args.Length > 2 && args[2] == "tcp";

        KinectSensor sensor = KinectSensor.GetDefault();
        sensor.Open();
        BodyFrameReader reader = sensor.BodyFrameSource.OpenReader();
        Body[] bodies = new Body[sensor.BodyFrameSource.BodyCount];

        UdpClient udp = tcp ? null : new UdpClient();
        TcpClient client = tcp ? new TcpClient(host, port) : null;
        NetworkStream stream = tcp ? client.GetStream() : null;

        reader.FrameArrived += (sender, e) =>
        {
            using (BodyFrame frame = e.FrameReference.AcquireFrame())
            {
                if (frame == null)
                {
                    return;
                }
                frame.GetAndRefreshBodyData(bodies);
                byte[] data = Encoding.UTF8.GetBytes(
                    Encode(frame.RelativeTime.TotalSeconds, bodies));
                if (data.Length > MaxMessageBytes)
                {
                    return;
                }
                if (tcp)
                {
                    stream.Write(data, 0, data.Length);
                    stream.WriteByte((byte)'\n');
                }
                else
                {
                    udp.Send(data, data.Length, host, port);
                }
            }
        };

        Console.WriteLine("Sending Kinect v2 bodies to {0}:{1} over {2}; Enter to stop.",
                          host, port, tcp ? "tcp" : "udp");
        Console.ReadLine();
        reader.Dispose();
        sensor.Close();
    }

    private static string Num(double value)
    {
        return value.ToString("0.#####", CultureInfo.InvariantCulture);
    }

    // {"t": s, "bodies": [{"id": slot + 1, "joints": {"SpineBase": {"p": [x, y, z],
    //  "q": [x, y, z, w], "s": "Tracked"}, ...}}]} in camera space, metres.
    private static string Encode(double time, Body[] bodies)
    {
        var text = new StringBuilder();
        text.Append("{\"t\":").Append(Num(time)).Append(",\"bodies\":[");
        bool firstBody = true;
        for (int slot = 0; slot < bodies.Length; slot++)
        {
            Body body = bodies[slot];
            if (body == null || !body.IsTracked)
            {
                continue;
            }
            text.Append(firstBody ? "" : ",").Append("{\"id\":").Append(slot + 1);
            text.Append(",\"joints\":{");
            firstBody = false;
            bool firstJoint = true;
            foreach (var pair in body.Joints)
            {
                Joint joint = pair.Value;
                if (joint.TrackingState == TrackingState.NotTracked)
                {
                    continue;
                }
                CameraSpacePoint p = joint.Position;
                Vector4 q = body.JointOrientations[pair.Key].Orientation;
                text.Append(firstJoint ? "" : ",").Append('"').Append(pair.Key).Append("\":{");
                text.Append("\"p\":[").Append(Num(p.X)).Append(',').Append(Num(p.Y))
                    .Append(',').Append(Num(p.Z)).Append("],");
                text.Append("\"q\":[").Append(Num(q.X)).Append(',').Append(Num(q.Y))
                    .Append(',').Append(Num(q.Z)).Append(',').Append(Num(q.W)).Append("],");
                text.Append("\"s\":\"").Append(joint.TrackingState).Append("\"}");
                firstJoint = false;
            }
            text.Append("}}");
        }
        return text.Append("]}").ToString();
    }
}
